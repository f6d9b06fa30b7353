"""
Rate table (IEEE Std 1431): scale factor, nonlinearity, asymmetry, cross-axis, misalignment.

The part, calibrated at the factory (:func:`electronics.calibrate`), lies flat (1 g on E3) on
a rate table and turns at constant rates about E1, E2 and E3 over its rated range
(``readout.rated_range``; by default its measurement range; ``options.full_scale`` overrides
both). At each rate the whole chain runs, the emulator's slow model with the readout filter,
the range's saturation and the LSB rounding (noiseless: a lab averages the noise away); each
reading is the mean output over ``DWELL`` s after the rotor and filter settle. Over the
rated range, per sensed axis: the scale factor (best-fit line; in LSB per deg/s, the slope
of the output codes, when the output is quantized), the nonlinearity (largest residual from
it, % of the rated range), the asymmetry of the positive and negative slopes, the
cross-axis sensitivity to the other in-plane rate and the sensitivity to the normal rate
Om3 (their best-fit slopes over the sensed axis'), and the misalignment of the sensed axis:
the angle of its measured direction (the three slopes) from its package axis.

The measurement range is the largest rate the rotor reads within ``RANGE_FALLOFF`` of its
small-rate scale factor with the rim clear of the gap (the paper's large-rate falloff, the
full model's steady periodic response with the part's loops settled,
:func:`loops.steady_reading`), at most the rate the models carry and capped by the 16-bit
output code when the output is quantized; the small-rate scale factor is the steady
readings' over +-the calibration's rate, and the falloff table at the paper's rates is the
full model's too.
"""

import math
from typing import NamedTuple

import numpy as np

from gyro_sim.lab.bench import noiseless, rest_inputs, settle_time
from gyro_sim.lab.options import Options
from gyro_sim.model import electronics, loops
from gyro_sim.model.emulator import carried_rate, Emulator
from gyro_sim.model.params import Config

#: Scale-factor falloff (reading / rate below the small-rate value) that ends the range:
#: 0.1 %, so the nonlinearity over the range is of the order datasheets state.
RANGE_FALLOFF = 0.001
#: Largest code of a 16-bit two's-complement output.
CODE_MAX = 2**15 - 1
#: Relative precision of the range's bisection.
RANGE_PRECISION = 0.02
#: Largest rate the range search tries (rad/s).
RANGE_CEILING = 3000.0
#: Seconds each rate is read for, once settled, and the rate of the inputs (Hz).
DWELL = 2.0
INPUT_RATE = 1000.0


class RateTable(NamedTuple):
    """Rate-table results per sensed axis (SI: rad/s, ratios)."""

    rates: np.ndarray                # (n,) rad/s, over the rated range
    readings: np.ndarray             # (3, n, 2) rad/s: [axis of the rate, rate, sensed axis]
    scale_factor: np.ndarray         # (2,) reading per rate, best-fit slope
    sensitivity: np.ndarray          # (2, 3) best-fit slopes: sensed axis x axis of the rate
    small_rate_scale_factor: np.ndarray  # (2,) reading per rate at the calibration's rates
    nonlinearity: np.ndarray         # (2,) % of the rated range, largest residual
    asymmetry: np.ndarray            # (2,) %, (SF+ - SF-) / mean of the two
    cross_axis: np.ndarray           # (2,) %, axis 1 per rate about E2 and 2 per E1
    normal_rate: np.ndarray          # (2,) %, each axis per rate about E3 (Om3)
    misalignment: np.ndarray         # (2,) rad, the sensed axis' angle from its package axis
    rated_range: float               # rad/s, the range the table turns over
    full_scale: float                # rad/s, the measurement range
    mechanical_range: float          # rad/s, where the falloff or the gap ends the reading
    falloff: list[tuple[float, float, float, float]]  # electronics.nonlinearity_table rows


def _axis_rate(axis: int, rate: float) -> np.ndarray:
    om = np.zeros(3)
    om[axis] = rate
    return om


def _within_range(config: Config, part: electronics.Readout, rate: float, sf0) -> bool:
    contact = config.device.gap / config.device.radius
    for axis in (0, 1):
        steady = loops.steady_reading(config, part, _axis_rate(axis, rate))
        if steady.tilt >= contact:
            return False
        if abs(steady.rates[axis] / rate / sf0[axis] - 1) > RANGE_FALLOFF:
            return False
    return True


def mechanical_range(config: Config, part: electronics.Readout, sf0: np.ndarray) -> float:
    """
    Largest rate (rad/s) read within RANGE_FALLOFF of the small-rate scale factor ``sf0``.

    At most the rate the models carry (:func:`emulator.carried_rate`): a part read by force
    rebalance holds its tilts far from the gap.
    """
    ceiling = min(RANGE_CEILING, carried_rate(config, part))
    low, high = 0.1, 0.2
    while high < ceiling and _within_range(config, part, high, sf0):
        low, high = high, min(2 * high, ceiling)
    if high == ceiling and _within_range(config, part, ceiling, sf0):
        return ceiling
    while high / low - 1 > RANGE_PRECISION:
        mid = math.sqrt(low * high)
        low, high = (mid, high) if _within_range(config, part, mid, sf0) else (low, mid)
    return low


def chain_reading(config: Config, rate_si: np.ndarray, rate_range: float) -> np.ndarray:
    """Both axes' mean output (rad/s) of the whole chain at a constant rate, settled."""
    settle = settle_time(config)
    n = int(math.ceil((settle + DWELL) * INPUT_RATE)) + 1
    t = np.arange(n) / INPUT_RATE
    w, f = rest_inputs(n)
    w[:] = rate_si
    readings = Emulator(config, rate_range=rate_range).run(t, w, f)
    return readings.rate[t > settle].mean(axis=0)


def rate_table(config: Config, options: Options) -> RateTable:
    """Run the rate table on ``config`` (at its temperature) as the module docstring says."""
    part = electronics.calibrate(config)
    sf0 = np.diag(loops.sensitivity(config, part)).copy()
    mech = mechanical_range(config, part, sf0)
    full_scale = mech
    if config.readout.resolution > 0:
        full_scale = min(full_scale, CODE_MAX * config.readout.resolution)
    rated = options.full_scale or config.readout.rated_range or full_scale
    chain = noiseless(config)
    rates = np.linspace(-rated, rated, options.rate_points)
    readings = np.array([[chain_reading(chain, _axis_rate(axis, r), full_scale) for r in rates]
                         for axis in (0, 1, 2)])
    sensitivity = np.array([[np.polyfit(rates, readings[axis, :, k], 1)[0]
                             for axis in (0, 1, 2)] for k in (0, 1)])
    scale = np.diag(sensitivity[:, :2]).copy()
    nonlinearity = np.empty(2)
    asymmetry = np.empty(2)
    for k in (0, 1):
        own = readings[k, :, k]
        slope, offset = np.polyfit(rates, own, 1)
        nonlinearity[k] = 100 * np.abs(own - (slope * rates + offset)).max() / (abs(slope) * rated)
        plus, minus = rates >= 0, rates <= 0
        sf_plus = np.polyfit(rates[plus], own[plus], 1)[0]
        sf_minus = np.polyfit(rates[minus], own[minus], 1)[0]
        asymmetry[k] = 100 * (sf_plus - sf_minus) / ((sf_plus + sf_minus) / 2)
    cross = 100 * np.array([sensitivity[0, 1] / scale[0], sensitivity[1, 0] / scale[1]])
    normal = 100 * sensitivity[:, 2] / scale
    off_axis = np.array([np.hypot(sensitivity[0, 1], sensitivity[0, 2]),
                         np.hypot(sensitivity[1, 0], sensitivity[1, 2])])
    misalignment = np.arctan2(off_axis, np.abs(scale))
    falloff = [tuple(float(v) for v in row) for row in electronics.nonlinearity_table(config)]
    return RateTable(rates, readings, scale, sensitivity, sf0,
                     nonlinearity, asymmetry, cross, normal, misalignment, float(rated),
                     float(full_scale), float(mech), falloff)
