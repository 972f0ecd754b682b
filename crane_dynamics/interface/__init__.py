"""The ROS interface layer: topic names, QoS, frames and the message builders over crane states."""
