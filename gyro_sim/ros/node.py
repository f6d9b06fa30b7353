"""
The ``gyro_node`` executable: the ROS 2 face of the gyroscope emulator.

``main()`` follows the Jazzy talker of ros2/demos. rclpy's default signal handlers cover
SIGINT and SIGTERM: either one shuts the context down, spinning ends and the process exits
with status 0. The executor is created before "gyro_node ready" is logged, because
``rclpy.spin()`` builds its executor on first use and fails with RCLError when a signal has
already shut the context down. A signal that arrives while the executor waits can also
surface as RCLError ("context is not valid") from ``spin()``: once the context is down that is
the shutdown we asked for, not a failure.
"""

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from gyro_sim.ros.dds_env import apply_loopback_default, DISCOVERY_RANGE_VAR, LOOPBACK_RANGE


class GyroNode(Node):
    """The gyroscope emulator node; it has no publishers or parameters yet."""

    def __init__(self) -> None:
        super().__init__('gyro_node')


def main(args: list[str] | None = None) -> None:
    """
    Run ``gyro_node`` until SIGINT or SIGTERM.

    :param args: command line arguments for rclpy, ``sys.argv`` when None
    """
    # rcl reads the discovery range in rclpy.init(), so the default must be in place first.
    loopback_applied = apply_loopback_default()
    rclpy.init(args=args)
    node = GyroNode()
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        if loopback_applied:
            node.get_logger().info(
                f'{DISCOVERY_RANGE_VAR} was unset; using {LOOPBACK_RANGE} (DDS stays on loopback)'
            )
        node.get_logger().info('gyro_node ready')
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RCLError:
        if rclpy.ok():
            raise  # a real failure: the context is still up
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
