"""
The ROS 2 side of gyro_sim: the node and the rule that keeps DDS on loopback.

Only modules in this package may import rclpy or ROS message packages, and
``gyro_sim.ros.dds_env`` must stay importable without them.
"""
