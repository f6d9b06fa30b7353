"""
Exceptions that gyro_sim raises for problems a user can fix.

The ``gyro-sim`` command prints them as one line, ``gyro-sim: error: <message>``, and exits
with status 2; anything else is a bug and keeps its traceback.
"""


class GyroSimError(Exception):
    """Base class of the errors reported to the user without a traceback."""


class ConfigError(GyroSimError):
    """A parameter or configuration file is missing, malformed or out of range."""
