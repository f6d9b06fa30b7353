"""
gyro_sim: a ROS 2 emulation of a MEMS rotary rate gyroscope.

The package keeps the physics (``gyro_sim.model``) free of ROS; ``gyro_sim.ros`` holds the
node and everything that touches rclpy, and ``gyro_sim.cli`` the ``gyro-sim`` command.
"""

__version__ = '0.1.0'
