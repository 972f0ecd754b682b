# The node's case: the drum follows a trapezoidal speed command, the hook height is an outcome.
# 0.9 rad/s of drum speed hoists the paper's crane at 0.9 * 0.65 * 2 / 12 = 0.0975 m/s.
name: drum_lift
crane: ../polar_crane.yaml
start:
  at_equilibrium: true
step: 0.05
output_period: 0.1
drive:
  mode: drum_speed
  profile: trapezoid
  peak: 0.9             # rad/s
  ramp: 4.0             # s
  distance: 90.0        # rad of drum rotation (about 9.75 m of lift)
  settle: 5.0
