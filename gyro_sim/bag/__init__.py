"""
MCAP recordings in rosbag2's layout: message definitions, a writer, a reader, the replay core.

Reading needs no rclpy (:mod:`gyro_sim.bag.reader` works on the records); writing and the
replay serialize and deserialize with rclpy, as the node does.
"""
