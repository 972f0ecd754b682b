# A 5 m trolley move along the bridge while hoisting 5 m: the control engineer's case for
# anti-sway control. The block starts at rest at its equilibrium below (0, 0, -30); the trolley
# accelerates at its limit (0.1 m/s^2 for 2 s), runs at 0.2 m/s and stops 5 m out, and the
# block swings in the trolley frame (`crane-dynamics analyze`: swing_trolley_frame.png).
name: trolley_move
crane: ../polar_crane.yaml
start:
  hook_position: [0.0, 0.0, -30.0]
  at_equilibrium: true
step: 0.05              # s
output_period: 0.1      # s
drive:
  mode: hoist_speed
  profile: trapezoid
  peak: 0.1             # m/s
  ramp: 5.0             # s
  distance: 5.0         # m
  settle: 20.0          # s: the swing after the move
trolley:
  profile: trapezoid
  peak: 0.2             # m/s along the bridge
  ramp: 2.0             # s
  distance: 5.0         # m
