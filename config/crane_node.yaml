# Parameters of crane_node (docs/node.md has the full table with ranges).
#   crane_node --ros-args --params-file config/crane_node.yaml
#   ros2 run crane_dynamics crane_node --ros-args --params-file \
#     $(ros2 pkg prefix crane_dynamics)/share/crane_dynamics/config/crane_node.yaml
# Floating-point parameters must be written with a decimal point (50.0, not 50).
/**:
  ros__parameters:
    # Crane description; empty = the installed share/crane_dynamics/config/polar_crane.yaml.
    crane_config: ""
    publish_rate: 50.0            # Hz of simulation time
    internal_step: 0.02           # s; the publish period must be a whole number of steps
    # start_position: [0.0, 0.0, -30.0]   # default: the crane config's block.start_position
    start_at_equilibrium: false
    track_equilibrium: true       # compute static_pose every step
    # load_mass, drum_max_speed, drum_max_acceleration default to the crane config's values;
    # load_mass can be changed at run time: ros2 param set /crane_node load_mass 50000.0
    # load_mass: 100000.0
    # drum_max_speed: 1.2
    # drum_max_acceleration: 0.5
    command_timeout: 0.5          # s; older commands ramp the drum (trolley, bridge) to a stop
    frame_id: world               # poses, twists, markers; TF: world -> bridge -> trolley
    bridge_frame_id: crane_bridge
    trolley_frame_id: crane_trolley   # hook_pose_trolley; parent of the block and the axles
    block_frame_id: hook_block
    # frame_prefix: "crane1/"     # default: the namespace and '/' (none in the root namespace)
    record_path: ""               # MCAP file to record to; empty = no recording
    publish_clock: false          # publish /clock and run at real_time_factor
    real_time_factor: 1.0
    marker_rate: 10.0             # Hz; 0 = no markers
    diagnostics_rate: 1.0         # Hz (wall clock)
    thread_priority: 0            # SCHED_FIFO 1-99 for the node's thread; 0 = normal (an integer)
