"""
Temperature sweep: bias and scale factor from -40 to 85 deg C, and their coefficients.

The part is calibrated once, at its reference temperature (:meth:`Config.reference`), as at the
factory; at each temperature of the sweep (:meth:`Config.at_temperature`: stiffnesses, Q
factors and, with ``drive.tracking: resonance``, the drive move) it lies still, flat, and turns
at +-``SWEEP_RATE`` about each axis. The readings are the full model's steady responses through
the factory's readout, the part's loops settled there (:func:`loops.steady_reading`; by force
rebalance, the command's): bias = the zero-rate reading, scale factor = the central difference
of the readings per rate. The coefficients are the slopes of least-squares lines over the sweep
(rad/s per K and 1/K), beside the closed forms at T0
(:func:`gyro_sim.model.temperature.coefficients`); the largest excursion from the reference
value is reported too, since the curves need not be straight (with a fixed drive they bend).
"""

from typing import NamedTuple

import numpy as np

from gyro_sim.lab.options import Options
from gyro_sim.model import electronics, loops, temperature
from gyro_sim.model.params import Config

#: Rate of the scale-factor points (rad/s): deep in the linear range.
SWEEP_RATE = 0.1


class TemperatureSweep(NamedTuple):
    """Bias and scale factor against temperature (SI), per sensed axis."""

    temperature: np.ndarray     # (n,) deg C
    reference: float            # deg C, where the part was calibrated (one of temperature)
    bias: np.ndarray            # (n, 2) rad/s, trimmed zero-rate reading
    scale_factor: np.ndarray    # (n, 2) reading per rate
    bias_tc: np.ndarray         # (2,) rad/s per K, slope of the best-fit line
    scale_factor_tc: np.ndarray  # (2,) 1/K, slope of the best-fit line over the reference SF
    bias_excursion: np.ndarray  # (2,) rad/s, largest |bias(T) - bias(T0)| over the sweep
    scale_factor_excursion: np.ndarray  # (2,) largest |SF(T) / SF(T0) - 1|
    closed_form: temperature.Coefficients  # the leading-order coefficients at T0


def temperature_sweep(config: Config, options: Options) -> TemperatureSweep:
    """Sweep the temperatures of ``options`` as the module docstring says."""
    reference = config.reference()
    part = electronics.calibrate(reference)
    temps = np.array(sorted(set(options.temperatures) | {reference.temperature.initial_c}))
    bias = np.empty((len(temps), 2))
    scale = np.empty((len(temps), 2))
    for i, temp in enumerate(temps):
        hot = config.at_temperature(float(temp))
        bias[i] = loops.steady_reading(hot, part).rates  # its loops settle there
        for axis in (0, 1):
            om = np.zeros(3)
            om[axis] = SWEEP_RATE
            up, down = (loops.steady_reading(hot, part, sign * om).rates for sign in (1, -1))
            scale[i, axis] = (up[axis] - down[axis]) / (2 * SWEEP_RATE)
    at_ref = int(np.flatnonzero(temps == reference.temperature.initial_c)[0])
    bias_tc = np.polyfit(temps, bias, 1)[0]
    scale_tc = np.polyfit(temps, scale / scale[at_ref], 1)[0]
    return TemperatureSweep(temps, reference.temperature.initial_c, bias, scale, bias_tc,
                            scale_tc, np.abs(bias - bias[at_ref]).max(axis=0),
                            np.abs(scale / scale[at_ref] - 1).max(axis=0),
                            temperature.coefficients(config))
