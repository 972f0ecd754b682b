<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>crane_dynamics</name>
  <version>0.1.0</version>
  <description>Rope-by-rope, pulley-by-pulley dynamics of a polar crane's hook block, as a ROS 2 node and Python tools.</description>
  <maintainer email="crane-dynamics@example.com">crane_dynamics developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <!-- /tf and /tf_static; the node runs without it (no TF) where it is missing -->
  <exec_depend>tf2_msgs</exec_depend>
  <!-- launch/crane.launch.py; RViz (rviz:=true) is optional and not a dependency -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>robot_state_publisher</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <!-- recording and analysis: mcap-ros2-support (a pip key) brings the mcap library too -->
  <exec_depend>mcap-ros2-support</exec_depend>
  <!-- No rosdep key, hence optional (setup.py's extras; requirements.txt installs them):
       zstandard and lz4 (the `compression` extra): without zstandard a recording is written
       uncompressed, with one line saying `pip install zstandard`, and reading another's
       zstd-compressed recording says the same; lz4 reads lz4-compressed files.
       dask, distributed, pyarrow and SALib (the `study` extra): `crane-dynamics study` says
       in one line what to install (docs/study.md). -->
  <!-- python-control (crane_dynamics.control, docs/control.md): rosdep installs it with pip -->
  <exec_depend>python-control-pip</exec_depend>
  <exec_depend>python3-pandas</exec_depend>
  <exec_depend>python3-bokeh-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <!-- the URDF is checked with the ROS URDF parser -->
  <test_depend>urdfdom_py</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
