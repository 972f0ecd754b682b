# The tolerance Monte Carlo of the 5 mm requirement: with the manufacturing tolerances of the
# paper's crane, how likely is the paper's lift (25 m from z = -30 m, config/scenarios/
# paper_lift.yaml) to move the hook more than 5 mm sideways per 10 m of lift, and which
# tolerance matters most?
#   crane-dynamics study config/studies/tolerances.yaml --out out/tolerances
#
# The tolerances are what a crane maker states on the drawings of a machined, welded crane; the
# paper gives none, so each is an assumption, said with its reason below. A stated tolerance +-t
# is drawn from a normal of standard deviation t/2 truncated at +-t: inspection rejects parts
# outside it, and a process that just meets a tolerance spreads about 2 sd to its limit (a
# conservative spread; a capable process with 3 sd inside would give smaller deviations).
# Draws are offsets from the crane file's nominal values (apply: offset).
#
# Not varied: the rope lengths. The model's rope length is fixed by the lift's start pose (the
# scenario's hook position), so a rope-length tolerance is a different start height, which a
# grid over block.start_position covers (config/studies/load_height_grid.yaml).
name: tolerances
scenario: ../scenarios/paper_lift.yaml
evaluate: scenario          # the paper's lift, dynamics and every metric
batch_size: 10              # cases per Dask task and per Parquet part file
retries: 2                  # a batch whose worker died is run again twice, then recorded lost
requirement:
  metric: static_deviation_per_10m   # the requirement is on the hook's path; the dynamic
  limit: 0.005                       # deviation also holds the swing from the paper's
                                     # non-equilibrium start (about 130 mm, every case)
monte_carlo:
  samples: 1000
  seed: 20261216
  parameters:
    # Trolley sheaves: shafts in bearing housings bored in the welded trolley frame after
    # welding; position of each bore +-2 mm over the frame's 1-2 m (between the general
    # tolerances of ISO 2768-1 for 1000-2000 mm, medium +-1.2 mm and coarse +-3 mm, allowing
    # for the frame's distortion). Fore-aft (x) and height (z) move the rope's line of action;
    # along the shaft (y) only the fleet angle, left out.
    - {field: "pulleys[id=2].centre[0]", distribution: truncated_normal, sd: 0.001, low: -0.002, high: 0.002}
    - {field: "pulleys[id=2].centre[2]", distribution: truncated_normal, sd: 0.001, low: -0.002, high: 0.002}
    - {field: "pulleys[id=4].centre[0]", distribution: truncated_normal, sd: 0.001, low: -0.002, high: 0.002}
    - {field: "pulleys[id=4].centre[2]", distribution: truncated_normal, sd: 0.001, low: -0.002, high: 0.002}
    - {field: "pulleys[id=6].centre[0]", distribution: truncated_normal, sd: 0.001, low: -0.002, high: 0.002}
    - {field: "pulleys[id=6].centre[2]", distribution: truncated_normal, sd: 0.001, low: -0.002, high: 0.002}
    - {field: "pulleys[id=8].centre[0]", distribution: truncated_normal, sd: 0.001, low: -0.002, high: 0.002}
    - {field: "pulleys[id=8].centre[2]", distribution: truncated_normal, sd: 0.001, low: -0.002, high: 0.002}
    - {field: "pulleys[id=10].centre[0]", distribution: truncated_normal, sd: 0.001, low: -0.002, high: 0.002}
    - {field: "pulleys[id=10].centre[2]", distribution: truncated_normal, sd: 0.001, low: -0.002, high: 0.002}
    # Hook-block sheaves: the block's side plates are line-bored in one set-up; +-1 mm
    # (ISO 2768-m for 400-1000 mm: +-0.8 mm, rounded up).
    - {field: "pulleys[id=1].centre[0]", distribution: truncated_normal, sd: 0.0005, low: -0.001, high: 0.001}
    - {field: "pulleys[id=1].centre[2]", distribution: truncated_normal, sd: 0.0005, low: -0.001, high: 0.001}
    - {field: "pulleys[id=3].centre[0]", distribution: truncated_normal, sd: 0.0005, low: -0.001, high: 0.001}
    - {field: "pulleys[id=3].centre[2]", distribution: truncated_normal, sd: 0.0005, low: -0.001, high: 0.001}
    - {field: "pulleys[id=5].centre[0]", distribution: truncated_normal, sd: 0.0005, low: -0.001, high: 0.001}
    - {field: "pulleys[id=5].centre[2]", distribution: truncated_normal, sd: 0.0005, low: -0.001, high: 0.001}
    - {field: "pulleys[id=7].centre[0]", distribution: truncated_normal, sd: 0.0005, low: -0.001, high: 0.001}
    - {field: "pulleys[id=7].centre[2]", distribution: truncated_normal, sd: 0.0005, low: -0.001, high: 0.001}
    - {field: "pulleys[id=9].centre[0]", distribution: truncated_normal, sd: 0.0005, low: -0.001, high: 0.001}
    - {field: "pulleys[id=9].centre[2]", distribution: truncated_normal, sd: 0.0005, low: -0.001, high: 0.001}
    - {field: "pulleys[id=11].centre[0]", distribution: truncated_normal, sd: 0.0005, low: -0.001, high: 0.001}
    - {field: "pulleys[id=11].centre[2]", distribution: truncated_normal, sd: 0.0005, low: -0.001, high: 0.001}
    # Sheave pitch diameters: the groove is turned; +-0.5 mm on the pitch diameter (a turned
    # groove of 710-800 mm holds IT11, 0.5 mm).
    - {field: "pulleys[id=2].diameter", distribution: truncated_normal, sd: 0.00025, low: -0.0005, high: 0.0005}
    - {field: "pulleys[id=4].diameter", distribution: truncated_normal, sd: 0.00025, low: -0.0005, high: 0.0005}
    - {field: "pulleys[id=6].diameter", distribution: truncated_normal, sd: 0.00025, low: -0.0005, high: 0.0005}
    - {field: "pulleys[id=8].diameter", distribution: truncated_normal, sd: 0.00025, low: -0.0005, high: 0.0005}
    - {field: "pulleys[id=10].diameter", distribution: truncated_normal, sd: 0.00025, low: -0.0005, high: 0.0005}
    - {field: "pulleys[id=1].diameter", distribution: truncated_normal, sd: 0.00025, low: -0.0005, high: 0.0005}
    - {field: "pulleys[id=3].diameter", distribution: truncated_normal, sd: 0.00025, low: -0.0005, high: 0.0005}
    - {field: "pulleys[id=5].diameter", distribution: truncated_normal, sd: 0.00025, low: -0.0005, high: 0.0005}
    - {field: "pulleys[id=7].diameter", distribution: truncated_normal, sd: 0.00025, low: -0.0005, high: 0.0005}
    - {field: "pulleys[id=9].diameter", distribution: truncated_normal, sd: 0.00025, low: -0.0005, high: 0.0005}
    - {field: "pulleys[id=11].diameter", distribution: truncated_normal, sd: 0.00025, low: -0.0005, high: 0.0005}
    # Sheave efficiency: 0.98 nominal, the usual design value for sheaves on rolling bearings
    # (about 0.96 on plain bearings); lubrication, seal drag and rope stiffness spread it by
    # +-0.005 (an assumption). The model has one efficiency for every sheave, so this is the
    # set's common spread.
    - {field: efficiency, distribution: truncated_normal, sd: 0.0025, low: -0.005, high: 0.005}
    # The load's centre of gravity, as its owner states it: +-25 mm horizontally, with no
    # knowledge of where within (uniform); its height does not move the hook sideways.
    - {field: load.mount_point, distribution: uniform, low: [-0.025, -0.025, 0.0], high: [0.025, 0.025, 0.0]}
    # The load's mass: weighed to +-1 % (a load cell of class 0.5 % plus rigging).
    - {field: load.mass, distribution: truncated_normal, sd: 500.0, low: -1000.0, high: 1000.0}
