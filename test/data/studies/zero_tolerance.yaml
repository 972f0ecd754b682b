# Every tolerance zero: each case must reproduce the nominal lift exactly.
name: zero_tolerance
scenario: short_lift.yaml
evaluate: scenario
batch_size: 2
monte_carlo:
  samples: 3
  seed: 1
  parameters:
    - {field: "pulleys[id=2].centre[0]", distribution: normal, sd: 0.0}
    - {field: "pulleys[7].centre", distribution: uniform, low: 0.0, high: 0.0}
    - {field: "pulleys[id=1].diameter", distribution: normal, sd: 0.0}
    - {field: efficiency, distribution: normal, sd: 0.0}
    - {field: load.mass, distribution: uniform, low: 0.0, high: 0.0}
    - {field: load.mount_point, distribution: normal, sd: [0.0, 0.0, 0.0]}
