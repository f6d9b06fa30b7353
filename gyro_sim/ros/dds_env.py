"""
The network rule of gyro_sim, in one place: DDS stays on loopback.

ROS 2 Jazzy reads ``ROS_AUTOMATIC_DISCOVERY_RANGE`` when ``rclpy.init()`` creates a context.
``LOCALHOST`` keeps discovery and data on 127.0.0.1; the ROS default (``SUBNET``) would
multicast on every interface. Nodes apply the loopback default before ``rclpy.init()`` and
respect an explicit choice; tests and scripts force loopback and pick their own domain.

This module must stay importable without rclpy: it only touches the environment.
"""

from collections.abc import Mapping, MutableMapping
import os

DISCOVERY_RANGE_VAR = 'ROS_AUTOMATIC_DISCOVERY_RANGE'
LOOPBACK_RANGE = 'LOCALHOST'
DOMAIN_ID_VAR = 'ROS_DOMAIN_ID'
LOG_DIR_VAR = 'ROS_LOG_DIR'
RMW_VAR = 'RMW_IMPLEMENTATION'

# Domain 0 is the ROS default and may be in use by other ROS software on this machine.
# 101 is the highest domain whose Fast DDS ports (7400 + 250 * domain + offsets) stay below
# Linux's ephemeral port range (32768 up), as the ROS 2 documentation on domain IDs states.
MIN_TEST_DOMAIN_ID = 1
MAX_TEST_DOMAIN_ID = 101


def apply_loopback_default(environ: MutableMapping[str, str] = os.environ) -> bool:
    """
    Set the discovery range to LOCALHOST unless the user chose one.

    An unset or empty variable counts as not chosen (rcl treats both as its default).
    Call this before ``rclpy.init()``.

    :param environ: the environment to change, ``os.environ`` by default
    :returns: True when the default was applied, so the caller can log it once
    """
    if environ.get(DISCOVERY_RANGE_VAR):
        return False
    environ[DISCOVERY_RANGE_VAR] = LOOPBACK_RANGE
    return True


def unique_domain_id(pid: int | None = None) -> int:
    """
    Derive a ROS domain id in 1..101 from a process id.

    :param pid: the process id to derive from, the current process by default
    :returns: a domain id in ``MIN_TEST_DOMAIN_ID..MAX_TEST_DOMAIN_ID``
    """
    if pid is None:
        pid = os.getpid()
    span = MAX_TEST_DOMAIN_ID - MIN_TEST_DOMAIN_ID + 1
    return MIN_TEST_DOMAIN_ID + pid % span


def loopback_test_env(
    domain_id: int | None = None,
    log_dir: str | None = None,
    base: Mapping[str, str] | None = None,
) -> dict[str, str]:
    """
    Return an environment for a test or script process that may start ROS.

    The copy forces ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, sets ``ROS_DOMAIN_ID`` and,
    when given, ``ROS_LOG_DIR``. It removes ``RMW_IMPLEMENTATION``: Fast DDS is the only RMW
    the wheels ship, and naming any other makes ``rclpy.init()`` exit the process with 102.

    :param domain_id: the domain to use, ``unique_domain_id()`` of this process by default
    :param log_dir: where ROS writes its log files; unchanged when None
    :param base: the environment to copy, ``os.environ`` by default
    :returns: a new dict, suitable as ``env=`` of ``subprocess``
    :raises ValueError: when ``domain_id`` is outside 1..101
    """
    if domain_id is None:
        domain_id = unique_domain_id()
    if not MIN_TEST_DOMAIN_ID <= domain_id <= MAX_TEST_DOMAIN_ID:
        raise ValueError(
            f'domain_id must be in {MIN_TEST_DOMAIN_ID}..{MAX_TEST_DOMAIN_ID}, got {domain_id}'
        )
    env = dict(os.environ if base is None else base)
    env[DISCOVERY_RANGE_VAR] = LOOPBACK_RANGE
    env[DOMAIN_ID_VAR] = str(domain_id)
    if log_dir is not None:
        env[LOG_DIR_VAR] = log_dir
    env.pop(RMW_VAR, None)
    return env
