"""The ROS 2 layer: ``crane_node`` (a thin adapter over the model), its parameters, and the
conversion of crane states to ROS messages (shared with the recording tools).

Only this package imports rclpy and message types; the model (:mod:`crane_dynamics.model`)
does not.
"""
