# The paper's run (Section 7): a 100 t load lifted 25 m from (0, 0, -30), with a trapezoidal
# hoisting speed (the paper's Fig. 11 is missing; 0.1 m/s with 5 s ramps is our assumption).
# The hook height is prescribed and the drum angle is an outcome, as in the paper.
name: paper_lift
crane: ../polar_crane.yaml
start:
  hook_position: [0.0, 0.0, -30.0]    # not an equilibrium: the block swings about its path
  at_equilibrium: false
step: 0.05              # s
output_period: 0.1      # s
drive:
  mode: hoist_speed
  profile: trapezoid
  peak: 0.1             # m/s
  ramp: 5.0             # s
  distance: 25.0        # m
  settle: 10.0          # s
