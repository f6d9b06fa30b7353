"""
Static test (IEEE Std 952): a long record at rest, 1 g on E3, and its Allan deviation.

The slow model runs the part still for ``options.static_duration`` (hours of simulated time
take minutes), recorded as a lab records a digital part: at its output data rate, each
sample the average of the readings over its period (:func:`gyro_sim.lab.bench.record`).
The rate is ``options.output_rate`` or, by default, the lowest of ``100 2^k`` Hz at least
``RATE_PER_BANDWIDTH`` times the part's bandwidth, so that the part's band, its filter's
skirt and the rotor's ringing stay below the record's Nyquist frequency instead of folding
into it; a rate below that is flagged (``aliased``). The readings come
``INPUT_PER_BANDWIDTH`` times the bandwidth apart or faster (``options.oversampling``
overrides), so the ones averaged are not aliased either. Per sensed axis: the mean output (the
residual bias), its standard deviation, the mean quadrature, and
:func:`gyro_sim.lab.allan.allan` of the rate record with the fitted IEEE terms, from
``SHORTEST_PERIODS`` periods of the bandwidth on (shorter cluster times see the readout
filter, not the noise terms); and the one-sided noise spectrum
(:func:`gyro_sim.lab.spectrum.spectrum`) with its density at ``options.density_frequency``.
"""

from collections.abc import Callable
import math
from typing import NamedTuple

import numpy as np

from gyro_sim.lab.allan import allan, AllanResult
from gyro_sim.lab.bench import record
from gyro_sim.lab.options import Options
from gyro_sim.lab.spectrum import Spectrum, spectrum
from gyro_sim.model.params import Config

#: Least record rate per unit of the part's bandwidth (the issue's "about 2.5 times").
RATE_PER_BANDWIDTH = 2.5
#: The lowest output data rate the lab picks (Hz); the others are its doublings.
BASE_RATE = 100.0
#: The readings averaged into each output sample come at least this many times the
#: bandwidth apart, and at least MIN_READINGS a period.
INPUT_PER_BANDWIDTH = 8.0
MIN_READINGS = 2
#: The Allan fit starts this many periods of the flat band's edge on: a 2-pole filter's
#: Allan variance of white noise is 3.4 % under N^2 / tau at 5 periods of its corner, 2.5 %
#: at 5 of its +-1 dB edge (17 % at one period); 10 would leave a part whose flicker floor
#: meets its white noise early (adxrs290.yaml) no cluster time where N shows.
SHORTEST_PERIODS = 5.0


class StaticResult(NamedTuple):
    """The static record's statistics (SI) and Allan deviation per sensed axis."""

    duration: float                  # s
    output_rate: float               # Hz, the record's rate
    input_rate: float                # Hz, the readings averaged into each sample
    bandwidth: float                 # Hz, the part's bandwidth the rate was checked against
    aliased: bool                    # the record rate is below RATE_PER_BANDWIDTH bandwidths
    mean: np.ndarray                 # (2,) rad/s, mean rate output at rest
    std: np.ndarray                  # (2,) rad/s, sample standard deviation
    quadrature: np.ndarray           # (2,) rad, mean quadrature
    allan: tuple[AllanResult, AllanResult]
    spectrum: Spectrum               # one-sided Welch spectrum of both axes


def record_rate(bandwidth: float) -> float:
    """Return the lowest ``BASE_RATE 2^k`` Hz at least ``RATE_PER_BANDWIDTH`` x ``bandwidth``."""
    if not bandwidth > 0 or not math.isfinite(bandwidth):
        raise ValueError(f'a record rate needs the part bandwidth, got {bandwidth!r} Hz')
    doublings = max(0, math.ceil(math.log2(RATE_PER_BANDWIDTH * bandwidth / BASE_RATE)))
    return BASE_RATE * 2**doublings


def readings_per_period(output_rate: float, bandwidth: float) -> int:
    """Return the fewest readings a period (MIN_READINGS or more) at INPUT_PER_BANDWIDTH."""
    return max(MIN_READINGS, math.ceil(INPUT_PER_BANDWIDTH * bandwidth / output_rate - 1e-9))


def static(config: Config, options: Options, bandwidth: float, shortest: float | None = None,
           progress: Callable[[float], None] | None = None) -> StaticResult:
    """
    Record ``config`` at rest and fit its noise terms (the module docstring).

    ``bandwidth`` (Hz): the part's, which sets the record rate; ``shortest`` (s): the Allan
    fit's shortest cluster time, by default ``SHORTEST_PERIODS`` periods of ``bandwidth``.
    """
    shortest = SHORTEST_PERIODS / bandwidth if shortest is None else shortest
    # a part with an output stage records at its own data rate (bench.record)
    rate = config.output.data_rate_hz or options.output_rate or record_rate(bandwidth)
    oversampling = options.oversampling or readings_per_period(rate, bandwidth)
    rec = record(config, options.static_duration, rate, oversampling, progress)
    return StaticResult(options.static_duration, rec.output_rate, rec.input_rate,
                        float(bandwidth), bool(rec.output_rate < RATE_PER_BANDWIDTH * bandwidth),
                        rec.rate.mean(axis=0), rec.rate.std(axis=0),
                        rec.quadrature,
                        tuple(allan(rec.rate[:, k], rec.output_rate, shortest)
                              for k in (0, 1)),
                        spectrum(rec.rate, rec.output_rate, options.density_frequency))
