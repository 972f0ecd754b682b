# The paper's example polar crane (Section 7, Table 2), in REP 103 coordinates (x forward, y left,
# z up), SI units. The world origin is the centre of fixed pulley 6. See
# ../shared/paper/example_crane.md and docs/model.md for the assumptions (drum, inertia).
name: paper_polar_crane
gravity: 9.80665
# Per-sheave efficiency eta (Eq. 30). Either a number in (0, 1] or the two resistances:
#   efficiency: {bearing_friction: 0.01455, rope_stiffness: 0.005816}
efficiency: 0.98
# Below this rope speed over a sheave (m/s) the friction step is blended smoothly to zero.
friction_smoothing_speed: 0.01

block:
  mass: 4800.0
  inertia: [1808.0, 1424.0, 1184.0]      # Jxx, Jyy, Jzz about the centroid (assumed solid box)
  start_position: [0.0, 0.0, -30.0]      # centroid, world; not an equilibrium

load:
  mass: 100000.0
  mount_point: [0.0, 0.0, -0.439]         # block frame

# Fixed pulleys: centre in the trolley's frame (the world's while the trolley and the bridge
# stand at 0, see `travel`). Movable pulleys (body: block): centre in the block frame.
pulleys:
  - {id: 2,  diameter: 0.710, centre: [0.0,  0.415, 0.0],  shaft: [0, 1, 0], body: trolley}
  - {id: 4,  diameter: 0.710, centre: [0.0,  0.210, 0.0],  shaft: [0, 1, 0], body: trolley}
  - {id: 6,  diameter: 0.710, centre: [0.0,  0.000, 0.0],  shaft: [0, 1, 0], body: trolley}
  - {id: 8,  diameter: 0.710, centre: [0.0, -0.210, 0.0],  shaft: [0, 1, 0], body: trolley}
  - {id: 10, diameter: 0.710, centre: [0.0, -0.415, 0.0],  shaft: [0, 1, 0], body: trolley}
  - {id: 1,  diameter: 0.800, centre: [0.0,  0.515, 0.55], shaft: [0, 1, 0], body: block}
  - {id: 3,  diameter: 0.710, centre: [0.0,  0.315, 0.55], shaft: [0, 1, 0], body: block}
  - {id: 5,  diameter: 0.710, centre: [0.0,  0.105, 0.55], shaft: [0, 1, 0], body: block}
  - {id: 7,  diameter: 0.710, centre: [0.0, -0.105, 0.55], shaft: [0, 1, 0], body: block}
  - {id: 9,  diameter: 0.710, centre: [0.0, -0.315, 0.55], shaft: [0, 1, 0], body: block}
  - {id: 11, diameter: 0.800, centre: [0.0, -0.515, 0.55], shaft: [0, 1, 0], body: block}

# Assumed drum (the paper's Table 1 is missing): duplex, both rope ends leave on the +x side.
drum:
  type: duplex
  pitch_radius: 0.65
  groove_pitch: 0.018
  centre: [-0.25, 0.0, 1.2]
  axis: [0, -1, 0]              # positive drum angle = right-handed about this axis = hoisting
  max_speed: 1.2                # rad/s (0.13 m/s hook speed)
  max_acceleration: 0.5         # rad/s^2
  brake_deceleration: 2.0       # rad/s^2: the hoist brake (emergency stop) stops 1.2 rad/s in 0.6 s
  ends:
    # groove_limits: axial coordinates along `axis` from the drum centre (m); the rope is
    # anchored at the outer end, and `travel` says where the entry moves while hoisting.
    - {id: left,  entry: [0.40,  1.30, 1.2], travel: toward_centre, groove_limits: [-1.45, -0.55], dead_wraps: 2}
    - {id: right, entry: [0.40, -1.30, 1.2], travel: toward_centre, groove_limits: [0.55, 1.45],   dead_wraps: 2}

anchors: []

# The rope path from the left drum end to the right one. `wrap` is the sense in which the rope
# runs round each pulley, walking the path in this order, right-handed about the pulley's shaft.
# Equivalent to the paper's K = [1 2 3 4 5 6 7 8 9 10 11 -2; 1 2 1 2 1 4 2 1 2 1 2 1]: equal
# senses give an external tangent, opposite senses the internal (crossing) tangent 5-6.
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
  two_block_clearance: 0.3      # m between the rims of a movable and a fixed circle
  max_tension: 120000.0         # N per span, for diagnostics (WARN above)

# The polar crane's travel (assumed: the paper keeps the trolley and the bridge still). The
# bridge turns about the containment's vertical axis (the world z axis); the trolley runs along
# the bridge's x axis, its position measured from that axis. The geometry above is in the
# trolley's frame; at trolley_start 0 and bridge_start 0 it is the world's. Speeds are those of
# a 1000 MWe PWR's polar crane (trolley 18 m/min, bridge 20 m/min at a 19 m runway).
travel:
  runway_radius: 19.0           # m
  trolley_range: [-15.0, 15.0]  # m along the bridge
  trolley_start: 0.0            # m
  bridge_start: 0.0             # rad
  trolley_max_speed: 0.3        # m/s
  trolley_max_acceleration: 0.1 # m/s^2
  bridge_max_speed: 0.0175      # rad/s (0.33 m/s at the runway)
  bridge_max_acceleration: 0.005 # rad/s^2

# The rope: inextensible unless its axial stiffness E A (N) is given; a 36 mm steel wire rope
# (0.58 fill, 100 GPa on the metallic area) has about 5.9e7 N:
#   rope: {axial_stiffness: 5.9e7}
