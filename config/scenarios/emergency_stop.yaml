# The emergency stop during the paper's lift (paper_lift.yaml): 30 s in, hoisting at 0.1 m/s,
# the hoist brake engages and stops the drum at the crane's brake deceleration
# (drum.brake_deceleration); the brake then holds it while the drive would go on. `analyze`
# reports the dynamic factor (peak span tension over its static tension) and the lowest tension
# after the stop.
name: emergency_stop
crane: ../polar_crane.yaml
start:
  hook_position: [0.0, 0.0, -30.0]
  at_equilibrium: true
step: 0.05              # s
output_period: 0.05     # s: every step, for the tension peak
drive:
  mode: hoist_speed
  profile: trapezoid
  peak: 0.1             # m/s
  ramp: 5.0             # s
  distance: 4.5         # m: the lift would go on to 50 s
  settle: 10.0          # s
emergency_stop: 30.0    # s
