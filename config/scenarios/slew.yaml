# A 30 degree slew of the bridge with the trolley 10 m out: the trolley first runs out (0 to
# 52 s), then the bridge turns 30 degrees at 0.015 rad/s (0.15 m/s at the trolley) with 3 s
# ramps at its acceleration limit, and the block settles outward under the centrifugal field.
# The hoist stands still (a drum-speed drive of zero).
name: slew
crane: ../polar_crane.yaml
start:
  hook_position: [0.0, 0.0, -30.0]
  at_equilibrium: true
step: 0.05              # s
output_period: 0.1      # s
drive:
  mode: drum_speed
  profile: points
  points: [[0.0, 0.0], [125.0, 0.0]]
trolley:
  profile: trapezoid
  peak: 0.2             # m/s
  ramp: 2.0             # s
  distance: 10.0        # m
bridge:
  profile: points       # rad/s; 0.015 * (31.9066 + 3) = 0.5236 rad = 30 degrees
  points: [[0.0, 0.0], [55.0, 0.0], [58.0, 0.015], [89.9066, 0.015], [92.9066, 0.0]]
