"""The ROS 2 node: ``crane_node`` (a thin adapter over the model), its parameters, and the
helpers without rclpy it is wired from (commands, clock, diagnostics).

It builds on the model (:mod:`crane_dynamics.model`) and the ROS interface layer
(:mod:`crane_dynamics.interface`: topics, QoS, message builders, the recorder protocol); it does
not import the recording tools, which it reaches only through the recorder factory it is given.
"""
