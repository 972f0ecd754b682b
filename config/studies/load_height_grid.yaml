# A grid study: how the swing, the peak tensions and the pulley speeds of the node's drum lift
# (config/scenarios/drum_lift.yaml: 90 rad of drum, about 9.75 m, from a settled start) change
# with the load and the height the lift starts from.
#   crane-dynamics study config/studies/load_height_grid.yaml --out out/load_height_grid
name: load_height_grid
scenario: ../scenarios/drum_lift.yaml
evaluate: scenario
batch_size: 2
metrics: [static_deviation_per_10m, dynamic_deviation_per_10m, peak_tension, peak_span_tensions,
          peak_pulley_speed, peak_pulley_speeds, swing_period, swing_amplitude, lift]
grid:
  parameters:
    - field: load.mass                   # kg
      values: [25000, 50000, 75000, 100000]
    # The drum lift starts from the crane file's block start (settled): its height is where the
    # drum stands when the lift begins. From -15 m the block ends 5 m below the trolley, clear
    # of the 0.3 m two-block limit.
    - field: block.start_position[2]     # m, world z of the block's centroid
      values: [-30.0, -25.0, -20.0, -15.0]
