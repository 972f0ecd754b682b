# The emergency stop during the paper's lift (paper_lift.yaml): 30 s in, hoisting at the paper's
# 0.1 m/s, the hoist brake engages and stops the drum at the crane's brake deceleration
# (drum.brake_deceleration); the brake then holds it while the drive would go on. `analyze`
# (and `simulate`) report the dynamic factor (peak span tension over its static tension) and
# the lowest tension after the stop.
# The drive is the drum's (0.923 rad/s = 0.1 m/s over the 12 falls: 2 * 0.65 m / 12 per rad),
# so that the same scenario also runs a crane with an elastic rope (rope.axial_stiffness),
# whose hook height is not the drum's alone; with the inextensible rope it is the paper's lift.
name: emergency_stop
crane: ../polar_crane.yaml
start:
  hook_position: [0.0, 0.0, -30.0]
  at_equilibrium: true
step: 0.05              # s
output_period: 0.05     # s: every step, for the tension peak
drive:
  mode: drum_speed
  profile: trapezoid
  peak: 0.923           # rad/s (0.1 m/s of hoist)
  ramp: 5.0             # s
  distance: 41.5        # rad (4.5 m): the lift would go on to 50 s
  settle: 10.0          # s
emergency_stop: 30.0    # s
