# A quick tolerance Monte Carlo on the statics of a 0.5 m lift (three equilibria per case),
# for the runner's tests.
name: statics_tolerances
scenario: short_lift.yaml
evaluate: statics
statics_step: 0.25
batch_size: 2
metrics: [static_deviation_per_10m, peak_tension, peak_span_tensions, lift]
monte_carlo:
  samples: 12
  seed: 20261216
  parameters:
    - {field: "pulleys[id=2].centre[0]", distribution: truncated_normal, sd: 0.001, low: -0.002, high: 0.002}
    - {field: "pulleys[id=11].centre[2]", distribution: normal, sd: 0.001}
    - {field: efficiency, distribution: truncated_normal, sd: 0.004, low: -0.01, high: 0.01}
    - {field: load.mount_point, distribution: uniform, low: [-0.03, -0.03, 0.0], high: [0.03, 0.03, 0.0]}
