# A single-drum crane with one rope end dead-ended on the trolley, like the paper's Fig. 1(a):
# drum -> movable 1 -> fixed 2 -> movable 3 -> dead end, 4 falls. REP 103 frame, SI units.
# The drum and dead-end falls are vertical; the two falls at fixed pulley 2 lean by 0.03 rad.
name: single_drum_4fall
gravity: 9.80665
efficiency: 0.98
friction_smoothing_speed: 0.01

block:
  mass: 2000.0
  inertia: [400.0, 300.0, 300.0]
  start_position: [0.0, 0.0, -10.0]

load:
  mass: 20000.0
  mount_point: [0.0, 0.0, -0.3]

pulleys:
  - {id: 1, diameter: 0.5, centre: [0.0, 0.3, 0.0],  shaft: [0, 1, 0], body: block}
  - {id: 2, diameter: 0.5, centre: [0.0, 0.0, 0.0],  shaft: [0, 1, 0], body: trolley}
  - {id: 3, diameter: 0.5, centre: [0.0, -0.3, 0.0], shaft: [0, 1, 0], body: block}

drum:
  type: single
  pitch_radius: 0.4
  groove_pitch: 0.016
  centre: [-0.15, 0.0, 0.0]
  axis: [0, -1, 0]              # positive drum angle winds rope on
  max_speed: 1.5
  max_acceleration: 0.5
  ends:
    - {id: drum, entry: [0.25, 0.3, 0.0], travel: toward_centre, groove_limits: [-0.7, 0.7], dead_wraps: 2}

anchors:
  - {id: dead_end, point: [-0.25, -0.3, 0.0], body: trolley}

reeving:
  from: drum
  via:
    - {pulley: 1, wrap: ccw}
    - {pulley: 2, wrap: ccw}
    - {pulley: 3, wrap: ccw}
  to: dead_end

limits:
  two_block_clearance: 0.3
  max_tension: 80000.0
