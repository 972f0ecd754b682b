"""The ROS interface layer: what the node publishes and the recording tools write and read.

It sits between the model (:mod:`crane_dynamics.model`, below it) and the node, the recording
tools and the CLI (above it), and imports nothing of the package but the model and the
package-wide vocabulary beside it (:mod:`crane_dynamics.drive`'s drive kinds and inputs, used
by :mod:`.format` and :mod:`.recorder`; :mod:`crane_dynamics.errors`). Like foxglove's
``mcap_ros2`` ``well_known`` module it holds the shared vocabulary:

- :mod:`.topics`: topic names, message types and QoS of the node's interface;
- :mod:`.qos`: QoS profiles as plain data and their rosbag2 YAML form;
- :mod:`.messages`: the builders turning a :class:`~crane_dynamics.model.state.CraneState`
  into ROS messages (used by the node and by the recorder, so both hold identical messages);
- :mod:`.cdr`: CDR serialisation of those messages (mcap_ros2's encoder, exact bytes);
- :mod:`.msgdefs`: ``ros2msg`` schema texts as rosbag2 writes them;
- :mod:`.format`: the run file's constants (metadata names, topics, drive names);
- :mod:`.recorder`: the typed interface through which the node hands states to a recorder;
- :mod:`.tf`: the TF frames, transforms and odometry of the block (tf2_msgs where it exists);
- :mod:`.urdf`: the robot description of a crane, for robot_state_publisher and RViz.

- :mod:`.rclpy_qos`: the QoS profiles in rclpy's form, and back.

Only :mod:`.rclpy_qos` imports rclpy (the node and ``replay`` use it): the message packages and
everything else here work where rclpy is absent, e.g. on a laptop analysing a file.
"""
