"""
An assembly of parts on one board: frames, the board axes the parts read, the readings.

The board's readings come with their covariance.

A rotary part senses two axes (E1, E2); a board carries several parts, each with its own
configuration, noise seed and mounting, and reads each of its axes x, y, z from one part
channel (``rate_1`` about E1, ``rate_2`` about E2). Frames (docs/assembly.md):

- the board frame B, the frame the board's outputs are in;
- the board's misalignment ``misalignment_rpy``: the small rotation ``M`` of the frame the
  parts actually sit in from B (a board soldered or glued a little askew);
- each part's sensor frame E in that frame, ``mounting_rpy`` (``P``, the convention of
  :mod:`gyro_sim.model.rotation`), and its position on the board (m, a lever arm in B).

A channel then senses the rate along ``M P e_i`` in B: :meth:`Assembly.direction`. The board
reports the channel readings as they are (no correction of the misalignment: what an
uncalibrated board reports), and the covariance of the three readings is diagonal: each
channel's own variance, the channels' errors taken as independent (each part's noise has its
own seed; the model error budget has no known correlation).

:func:`assembly_from_dict` validates a mapping (one :class:`~gyro_sim.errors.ConfigError`
naming the key and the reason); :func:`gyro_sim.resources.load_device` reads a file, or a
shipped one by name.
"""

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
import math
import re
from typing import Any

import numpy as np

from gyro_sim.errors import ConfigError
from gyro_sim.model.params import check_seed, Config, config_from_dict
from gyro_sim.model.rotation import angle, matrix_rpy, rpy_matrix

#: The top-level key that makes a YAML file an assembly rather than a part's configuration.
ASSEMBLY_KEY = 'assembly'
#: A rotary part's sensed channels, in order: the rate about E1, the rate about E2.
CHANNELS = ('rate_1', 'rate_2')
#: The board's axes, in order.
BOARD_AXES = ('x', 'y', 'z')
#: Where the channels' variances sit in the board's row-major 3x3 covariance (the rest is 0:
#: the channels' errors are independent).
COVARIANCE_DIAGONAL = (0, 4, 8)
#: The largest board misalignment (rad, the rotation's angle): a small rotation, as the
#: misalignment of a soldered part is (about 3 degrees).
MAX_MISALIGNMENT = 0.05
#: How far (rad) a channel's sensing direction may be from the board axis it reads, the
#: misalignment included (about 6 degrees).
MAX_AXIS_ANGLE = 0.1
#: The farthest a part may sit from the board's origin (m).
MAX_POSITION = 1.0
#: A part's name: a ROS-name-safe namespace token.
NAME_PATTERN = re.compile(r'[A-Za-z][A-Za-z0-9_]*')
_PART_KEYS = ('name', 'config', 'seed', 'mounting_rpy', 'position')
_ASSEMBLY_KEYS = ('parts', 'misalignment_rpy', 'axes')


@dataclass(frozen=True)
class Part:
    """One part of an assembly."""

    name: str                                # its namespace: outputs on gyro/<name>/...
    config: Config                           # its configuration, with its own noise seed
    seed: int                                # its noise seed
    mounting_rpy: tuple[float, float, float]  # rad: E in the board's (misaligned) frame
    position: tuple[float, float, float]      # m: its lever arm in the board frame


@dataclass(frozen=True)
class Assembly:
    """Parts on a board and the part channel each board axis reads."""

    parts: tuple[Part, ...]
    misalignment_rpy: tuple[float, float, float]  # rad: the parts' frame in the board frame
    axes: tuple[tuple[int, int], ...]  # per board axis x, y, z: (part index, channel index)
    source: str = '<dict>'

    def part_rotation(self, k: int) -> np.ndarray:
        """Return ``M P`` of part ``k``: its E axes (columns) in the board frame."""
        return rpy_matrix(*self.misalignment_rpy) @ rpy_matrix(*self.parts[k].mounting_rpy)

    def direction(self, axis: int) -> np.ndarray:
        """Return the unit vector (board frame) whose rate board axis ``axis`` reads."""
        part, channel = self.axes[axis]
        return self.part_rotation(part)[:, channel]

    def sensing_matrix(self) -> np.ndarray:
        """Return the 3x3 matrix whose rows are the directions the board's x, y, z read."""
        return np.array([self.direction(axis) for axis in range(len(BOARD_AXES))])

    def channel_name(self, axis: int) -> str:
        """Return ``<part>.<channel>`` of board axis ``axis``."""
        part, channel = self.axes[axis]
        return f'{self.parts[part].name}.{CHANNELS[channel]}'

    def mounting(self, k: int, board_rpy: Sequence[float],
                 board_lever_arm: Sequence[float]) -> tuple[list[float], list[float]]:
        """
        Return part ``k``'s ``mounting_rpy`` and ``lever_arm`` in the input frame.

        ``board_rpy``, ``board_lever_arm``: the board's in the input frame (the node's
        parameters). The rotation is ``R_board M P``; the lever arm is the board's plus the
        part's position turned into the input frame.
        """
        board = rpy_matrix(*board_rpy)
        rpy = matrix_rpy(board @ self.part_rotation(k))
        lever = np.asarray(board_lever_arm, dtype=float) + board @ np.array(
            self.parts[k].position)
        return list(rpy), lever.tolist()

    def channel_values(self, part_values: Sequence[Sequence]) -> list:
        """
        Return, per board axis x, y, z, its channel's entry of each part's (E1, E2) values.

        ``part_values[k]``: part k's two values (numbers, or two columns); board axis ``a``
        reads its channel as the part reads it.
        """
        return [part_values[part][channel] for part, channel in self.axes]

    def board_rates(self, part_rates: Sequence[np.ndarray]) -> np.ndarray:
        """Return the board's readings (m, 3) from each part's rates (m, 2), same rows."""
        return np.column_stack(self.channel_values([r.T for r in part_rates]))

    def board_covariance(self, part_variances: Sequence[np.ndarray]) -> np.ndarray:
        """
        Return the covariance (m, 9; row-major 3x3) of the board's readings.

        ``part_variances``: each part's (m, 2) variances of its E1 and E2 rates; they sit at
        ``COVARIANCE_DIAGONAL``, the rest is 0 (the channels' errors are independent).
        """
        covariance = np.zeros((len(part_variances[0]), 9))
        covariance[:, COVARIANCE_DIAGONAL] = self.board_rates(part_variances)
        return covariance

    def map_configs(self, change: Callable[[Config], Config]) -> 'Assembly':
        """Return the assembly with ``change`` applied to each part's configuration."""
        return replace(self, parts=tuple(replace(p, config=change(p.config))
                                         for p in self.parts))

    def to_dict(self) -> dict[str, Any]:
        """Return the assembly as a mapping :func:`assembly_from_dict` reads (configs inline)."""
        return {ASSEMBLY_KEY: {
            'parts': [{'name': p.name, 'config': p.config.to_dict(), 'seed': p.seed,
                       'mounting_rpy': list(p.mounting_rpy), 'position': list(p.position)}
                      for p in self.parts],
            'misalignment_rpy': list(self.misalignment_rpy),
            'axes': {axis: self.channel_name(k) for k, axis in enumerate(BOARD_AXES)},
        }}


def is_assembly(data: Any) -> bool:
    """Whether a YAML document is an assembly (its top-level ``assembly:`` key)."""
    return isinstance(data, dict) and ASSEMBLY_KEY in data


def _triple(section: dict, key: str, where: str) -> tuple[float, float, float]:
    value = section.get(key, [0.0, 0.0, 0.0])
    if not isinstance(value, (list, tuple)) or len(value) != 3 or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            for v in value):
        raise ConfigError(f'{where}.{key}: expected a list of 3 finite numbers, got {value!r}')
    return tuple(float(v) for v in value)


def _mapping(value: Any, where: str, known: tuple[str, ...]) -> dict:
    if not isinstance(value, dict):
        raise ConfigError(f'{where}: expected a mapping, got {value!r}')
    unknown = sorted(set(value) - set(known), key=str)
    if unknown:
        raise ConfigError(f'{where}.{unknown[0]}: unknown key (known: {", ".join(known)})')
    return value


def _part(data: Any, where: str, load: Callable[[str], Config]) -> Part:
    section = _mapping(data, where, _PART_KEYS)
    for key in ('name', 'config', 'seed', 'mounting_rpy'):
        if key not in section:
            raise ConfigError(f'{where}.{key}: missing')
    name = section['name']
    if not isinstance(name, str) or not NAME_PATTERN.fullmatch(name):
        raise ConfigError(f'{where}.name: expected a ROS name token (a letter, then letters, '
                          f'digits or _), got {name!r}')
    seed = check_seed(section['seed'], f'{where}.seed')
    reference = section['config']
    try:
        if isinstance(reference, dict):  # inline, as a recording holds it
            config = config_from_dict(reference, source=f'{where}.config')
        elif isinstance(reference, str) and reference:
            config = load(reference)
        else:
            raise ConfigError(f'expected a shipped name, a path or a mapping, got {reference!r}')
    except ConfigError as error:
        raise ConfigError(f'{where}.config: {error}') from None
    position = _triple(section, 'position', where)
    if math.hypot(*position) > MAX_POSITION:
        raise ConfigError(f'{where}.position: must be within {MAX_POSITION} m of the board '
                          f'origin, got {list(position)}')
    return Part(name, config.with_seed(seed), seed, _triple(section, 'mounting_rpy', where),
                position)


def _channel(value: Any, where: str, parts: tuple[Part, ...]) -> tuple[int, int]:
    names = [p.name for p in parts]
    text = value if isinstance(value, str) else ''
    name, _, channel = text.partition('.')
    if name not in names or channel not in CHANNELS:
        raise ConfigError(f'{where}: expected <part>.<channel> with a part of {", ".join(names)}'
                          f' and a channel of {", ".join(CHANNELS)}, got {value!r}')
    return names.index(name), CHANNELS.index(channel)


def assembly_from_dict(data: Any, source: str = '<dict>',
                       load: Callable[[str], Config] | None = None) -> Assembly:
    """
    Validate an assembly mapping (docs/assembly.md) into an :class:`Assembly`.

    :param data: the YAML document, ``{'assembly': {...}}``
    :param source: where it was read from, for the error messages
    :param load: reads a part's ``config`` given by name or path; None: only inline
        configurations are accepted
    :raises ConfigError: naming the first bad key and why
    """
    if not is_assembly(data):
        raise ConfigError(f'{source}: expected a mapping with the section {ASSEMBLY_KEY}')
    if len(data) != 1:
        other = sorted(set(data) - {ASSEMBLY_KEY}, key=str)[0]
        raise ConfigError(f'{other}: unknown section (an assembly has only {ASSEMBLY_KEY})')
    section = _mapping(data[ASSEMBLY_KEY], ASSEMBLY_KEY, _ASSEMBLY_KEYS)

    def refused(reference: str) -> Config:
        raise ConfigError(f'{reference!r}: only inline configurations here')

    parts_data = section.get('parts')
    if not isinstance(parts_data, list) or not parts_data:
        raise ConfigError(f'{ASSEMBLY_KEY}.parts: expected a list of parts, got {parts_data!r}')
    parts = tuple(_part(p, f'{ASSEMBLY_KEY}.parts[{k}]', load or refused)
                  for k, p in enumerate(parts_data))
    for k, part in enumerate(parts):
        if part.name in [p.name for p in parts[:k]]:
            raise ConfigError(f'{ASSEMBLY_KEY}.parts[{k}].name: {part.name!r} names another '
                              'part already')
    for k, part in enumerate(parts[1:], 1):
        if part.config.output != parts[0].config.output:
            raise ConfigError(f'{ASSEMBLY_KEY}.parts[{k}].config: its output section differs '
                              f"from {parts[0].name}'s: a board samples its parts on one "
                              'clock (docs/assembly.md)')
    if parts[0].config.output.stamp_jitter_s:
        raise ConfigError(f'{ASSEMBLY_KEY}.parts[0].config: output.stamp_jitter_s must be 0 '
                          "on a board: each part's own jitter would stamp its samples apart")
    misalignment = _triple(section, 'misalignment_rpy', ASSEMBLY_KEY)
    if angle(rpy_matrix(*misalignment)) > MAX_MISALIGNMENT:
        raise ConfigError(f'{ASSEMBLY_KEY}.misalignment_rpy: a rotation of '
                          f'{angle(rpy_matrix(*misalignment)):.4g} rad, at most '
                          f'{MAX_MISALIGNMENT} (a small rotation; turn the parts with '
                          'their mounting_rpy)')
    where = f'{ASSEMBLY_KEY}.axes'
    axes_data = section.get('axes')
    if not isinstance(axes_data, dict) or sorted(axes_data, key=str) != list(BOARD_AXES):
        raise ConfigError(f'{where}: expected a mapping of x, y and z to a part channel, got '
                          f'{axes_data!r}')
    axes = tuple(_channel(axes_data[axis], f'{where}.{axis}', parts) for axis in BOARD_AXES)
    for k, channel in enumerate(axes):
        if channel in axes[:k]:
            raise ConfigError(f'{where}.{BOARD_AXES[k]}: {axes_data[BOARD_AXES[k]]} reads '
                              'another board axis already')
    assembly = Assembly(parts, misalignment, axes, source)
    for k, axis in enumerate(BOARD_AXES):
        d = assembly.direction(k)
        off = math.acos(min(1.0, max(-1.0, float(d[k]))))
        if off > MAX_AXIS_ANGLE:
            d = np.round(d, 6) + 0.0  # shown without rounding noise (6.1e-17, -0)
            raise ConfigError(
                f'{where}.{axis}: {axes_data[axis]} senses ({d[0]:.3g}, {d[1]:.3g}, '
                f'{d[2]:.3g}) in the board frame, {math.degrees(off):.3g} deg from +{axis} '
                f'(at most {math.degrees(MAX_AXIS_ANGLE):.3g} deg): turn its part '
                '(mounting_rpy) or read another channel')
    return assembly

