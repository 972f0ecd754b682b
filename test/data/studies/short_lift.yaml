# A short version of the paper's lift for the study tests: 0.5 m from the paper's start pose
# (not an equilibrium, so the block swings), 11 s simulated.
name: short_lift
crane: ../../../config/polar_crane.yaml
start:
  hook_position: [0.0, 0.0, -30.0]
  at_equilibrium: false
step: 0.05
output_period: 0.2
drive:
  mode: hoist_speed
  profile: trapezoid
  peak: 0.1
  ramp: 1.0
  distance: 0.5
  settle: 5.0
