"""The physics: crane description, rope geometry, tensions, kinematics, statics and dynamics.

numpy and scipy only: no rclpy and no message types in this package.
"""
