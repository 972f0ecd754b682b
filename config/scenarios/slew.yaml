# A 30 degree slew of the bridge with the trolley 10 m out: the trolley first runs out (0 to
# 42 s), then the bridge turns 30 degrees at 0.015 rad/s (0.15 m/s at the trolley) with 3 s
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
  points: [[0.0, 0.0], [115.0, 0.0]]
trolley:
  profile: trapezoid
  peak: 0.25            # m/s
  ramp: 2.0             # s
  distance: 10.0        # m
bridge:
  profile: points       # rad/s; 0.015 * (31.9066 + 3) = 0.5236 rad = 30 degrees
  points: [[0.0, 0.0], [45.0, 0.0], [48.0, 0.015], [79.9066, 0.015], [82.9066, 0.0]]
