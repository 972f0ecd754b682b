# The example crane (config/polar_crane.yaml) with every out-of-plane offset removed, for the
# independent planar reference (test/planar_reeving.py, test/test_model_planar_reference.py):
# every pulley centre at y = 0, the drum's rope entries 1 mm either side of its middle, and a
# groove pitch of 1e-5 m, so that the rope stays in the x-z plane to a millimetre (its fleet
# angles at most 1 mm over the shortest fall, 2.4 m: a span's length differs from its planar
# projection by less than 1e-7 of it) however the drum turns over the tested heights. The
# ends travel away from the centre while hoisting (anchored at the middle, 100 turns there to
# lower). Everything in the x-z plane is the example crane's.
name: planar_polar_crane
gravity: 9.80665
efficiency: 1.0
friction_smoothing_speed: 0.01

block:
  mass: 4800.0
  inertia: [1808.0, 1424.0, 1184.0]
  start_position: [0.0, 0.0, -30.0]

load:
  mass: 100000.0
  mount_point: [0.0, 0.0, -0.439]

pulleys:
  - {id: 2,  diameter: 0.710, centre: [0.0, 0.0, 0.0],  shaft: [0, 1, 0], body: trolley}
  - {id: 4,  diameter: 0.710, centre: [0.0, 0.0, 0.0],  shaft: [0, 1, 0], body: trolley}
  - {id: 6,  diameter: 0.710, centre: [0.0, 0.0, 0.0],  shaft: [0, 1, 0], body: trolley}
  - {id: 8,  diameter: 0.710, centre: [0.0, 0.0, 0.0],  shaft: [0, 1, 0], body: trolley}
  - {id: 10, diameter: 0.710, centre: [0.0, 0.0, 0.0],  shaft: [0, 1, 0], body: trolley}
  - {id: 1,  diameter: 0.800, centre: [0.0, 0.0, 0.55], shaft: [0, 1, 0], body: block}
  - {id: 3,  diameter: 0.710, centre: [0.0, 0.0, 0.55], shaft: [0, 1, 0], body: block}
  - {id: 5,  diameter: 0.710, centre: [0.0, 0.0, 0.55], shaft: [0, 1, 0], body: block}
  - {id: 7,  diameter: 0.710, centre: [0.0, 0.0, 0.55], shaft: [0, 1, 0], body: block}
  - {id: 9,  diameter: 0.710, centre: [0.0, 0.0, 0.55], shaft: [0, 1, 0], body: block}
  - {id: 11, diameter: 0.800, centre: [0.0, 0.0, 0.55], shaft: [0, 1, 0], body: block}

drum:
  type: duplex
  pitch_radius: 0.65
  groove_pitch: 1.0e-5
  centre: [-0.25, 0.0, 1.2]
  axis: [0, -1, 0]
  max_speed: 1.2
  max_acceleration: 0.5
  brake_deceleration: 2.0
  ends:
    - {id: left,  entry: [0.40,  0.001, 1.2], travel: away_from_centre, groove_limits: [-1.45, 0.0], dead_wraps: 2}
    - {id: right, entry: [0.40, -0.001, 1.2], travel: away_from_centre, groove_limits: [0.0, 1.45], dead_wraps: 2}

anchors: []

reeving:
  from: left
  via:
    - {pulley: 1,  wrap: ccw}
    - {pulley: 2,  wrap: ccw}
    - {pulley: 3,  wrap: ccw}
    - {pulley: 4,  wrap: ccw}
    - {pulley: 5,  wrap: ccw}
    - {pulley: 6,  wrap: cw}
    - {pulley: 7,  wrap: cw}
    - {pulley: 8,  wrap: cw}
    - {pulley: 9,  wrap: cw}
    - {pulley: 10, wrap: cw}
    - {pulley: 11, wrap: cw}
  to: right

limits:
  two_block_clearance: 0.3
  max_tension: 120000.0
