"""
Start-up time: power on to the output within its rated error of its final value, for good.

The part is powered on from rest (``drive_loop.start_from_rest``: the drive amplitude 0, its
loop bringing it up) lying flat and still, noiseless and unquantized (the lab averages the
noise away, the emulator leaves it out) with its readout filter, through the emulator (the
full model for the datasheet; the slow model carries the loop too). The start-up time is the
last reading off its final value (the record's last ``FINAL_SHARE``) by more than
``options.start_up_error``; the lock time the last with the fault ``drive unlocked`` (the
amplitude off by more than ``loops.LOCK``).

Closed forms (``docs/loops.md``, "The drive loop"): the amplitude loop is first order,
``1 - A = e^(-w_a t)`` (per drive period ``(1 - w_a T)^k``), so the lock time is
``ln(1 / LOCK) / w_a``; and while the amplitude loop is the slowest part of the chain the
trimmed output's error is the zero-rate reading's deficit ``(dB/dA) e^(-w_a t)``, with
``dB/dA`` the full model's steady zero-rate reading per unit of relative drive amplitude,
which gives the start-up time ``ln(|dB/dA| / error) / w_a`` (to second order in the deficit,
:func:`deficit_time`) plus the readout filter's group delay. It holds while the amplitude loop
is slower than the rotor, ``w_a <= sigma / 3`` with ``sigma = w_t / (2 Q_t)`` (the rotor's
time constant a third of the loop's); a faster loop leaves the rotor's ringing, which the
drive's ramp excites while a small amplitude leaves the tilts tuned, as what lasts. With
nulling or force rebalance on none is derived: their loops run on a plant that moves with the
amplitude (measured, ``docs/loops.md``).
"""

from dataclasses import replace
import math
from typing import NamedTuple

import numpy as np

from gyro_sim.lab.bench import noiseless, rest_inputs, rotor_time
from gyro_sim.lab.options import Options
from gyro_sim.model import loops, readout_chain
from gyro_sim.model.emulator import DRIVE_UNLOCKED, Emulator
from gyro_sim.model.params import Config

#: Readings a second while starting: the start-up time's resolution.
RATE_HZ = 5000.0
#: The record's last share whose mean is the final value.
FINAL_SHARE = 0.2
#: The record's length in time constants of the amplitude loop and of the rotor.
LOOP_CONSTANTS = 12.0
ROTOR_CONSTANTS = 12.0


class StartUp(NamedTuple):
    """Power-on from rest, and its closed forms (SI)."""

    error: float             # rad/s: the rated error
    time: np.ndarray         # (2,) s per axis: power on to within ``error`` of final, for good
    final: np.ndarray        # (2,) rad/s: the final value
    lock: float              # s: the drive amplitude within loops.LOCK of its set point
    lock_closed_form: float  # s: ln(1 / LOCK) / w_a of the per-period loop
    slope: np.ndarray        # (2,) rad/s per unit A: dB/dA, the steady zero-rate reading's
    curvature: np.ndarray    # (2,) rad/s per unit A^2: its d2B/dA2 (loops.reading_per_amplitude)
    leak: np.ndarray         # (2,) rad/s: what the nulling takes away from u = 0 (0: no nulling)
    closed_form: np.ndarray  # (2,) s: the deficit's time plus the filter's delay (NaN: with
                             # nulling or force rebalance, whose plants move with A)
    applies: bool            # a closed form, and the loop slower than the rotor: w_a <= sigma / 3
    duration: float          # s: the record


def amplitude_rate(config: Config) -> float:
    """Return the amplitude loop's rate ``w_a`` (1/s) as the per-period loop decays."""
    period = 2 * math.pi / config.reference().w_d
    pole = loops.drive(config).pole[0]
    return -math.log1p(-pole) / period


def nulling_rate(config: Config) -> float:
    """Return the quadrature nulling's rate ``w_c`` (1/s), 0 when it is off."""
    nulling = config.electronics.quadrature_nulling
    return 2 * math.pi * nulling.bandwidth_hz if loops.enabled(config) else 0.0


def deficit_time(slope: float, curvature: float, error: float, w_a: float) -> float:
    """
    Return when ``|B(1 - x) - B(1)| = error`` with ``x = e^(-w_a t)`` (s), to second order.

    ``B(1 - x) - B(1) = -B' x + B'' x^2 / 2``: the root in ``x`` nearest 0 (``B'`` alone when
    the curvature does not change it); 0 when the error is never above ``error``.
    """
    a, b = 0.5 * abs(curvature), abs(slope)
    sign = -math.copysign(1.0, slope * curvature)  # the quadratic term adds to the linear
    x = error / b if a == 0.0 else (
        (-b + math.sqrt(b * b + 4 * a * error)) / (2 * a) if sign > 0
        else (b - math.sqrt(max(b * b - 4 * a * error, 0.0))) / (2 * a))
    return max(-math.log(x), 0.0) / w_a if x < 1 else 0.0


def start_up(config: Config, options: Options, model: str = 'full') -> StartUp:
    """Power ``config`` on from rest and time its output into ``options.start_up_error``."""
    if not loops.drive_enabled(config):
        raise ValueError('a start-up needs the drive loop (electronics.drive_loop.enabled)')
    loop = replace(config.electronics.drive_loop, start_from_rest=True)
    part = replace(noiseless(config), electronics=replace(config.electronics, drive_loop=loop),
                   readout=replace(config.readout, resolution=0.0))
    w_a, w_c = amplitude_rate(config), nulling_rate(config)
    duration = LOOP_CONSTANTS * (1 / w_a + (1 / w_c if w_c else 0.0)) \
        + ROTOR_CONSTANTS * rotor_time(config)
    t = np.arange(int(math.ceil(duration * RATE_HZ)) + 1) / RATE_HZ
    readings = Emulator(part, model).run(t, *rest_inputs(len(t)))
    final = readings.rate[-int(FINAL_SHARE * len(t)):].mean(axis=0)
    error = options.start_up_error
    off = ~(np.abs(readings.rate - final) <= error)  # NaN (no whole period yet) is off
    times = np.array([t[np.flatnonzero(off[:, k])[-1]] if off[:, k].any() else 0.0
                      for k in range(2)])
    unlocked = np.flatnonzero(readings.faults.astype(int) & DRIVE_UNLOCKED)
    nan = np.full(2, math.nan)
    slope, curvature, leak, closed = nan, nan, nan, nan
    if not config.electronics.sense.rebalanced:  # force rebalance: no steady reading
        slope, curvature = loops.reading_per_amplitude(config)
        leak = loops.nulling_leak(config) if w_c else np.zeros(2)
        if not w_c:  # with nulling: its plant moves with A, no closed form (measured only)
            closed = np.array([deficit_time(slope[k], curvature[k], error, w_a)
                               for k in range(2)]) + readout_chain.group_delay(config)
    return StartUp(error, times, final, float(t[unlocked[-1]]) if unlocked.size else 0.0,
                   math.log(1 / loops.LOCK) / w_a, slope, curvature, leak, closed,
                   bool(np.all(np.isfinite(closed)) and w_a <= 1 / (3 * rotor_time(config))),
                   float(t[-1]))
