"""
The test bench: the emulated part driven through input records, as a lab drives a real one.

:func:`record` records the slow model (the node's) lying flat and still at the part's output
data rate, through the output stage's integrate-and-dump decimation
(:func:`gyro_sim.model.output.average`) of readings taken ``oversampling`` times faster (a
part with an output stage through that stage, at its own rate), in chunks so a progress bar
can follow; :func:`run` runs any input record; :func:`noiseless` is
the same part with every stochastic term off, for the deterministic tests (a lab averages
the noise away; the emulator can simply leave it out).
"""

from collections.abc import Callable
from dataclasses import replace
import math
from typing import NamedTuple

import numpy as np

from gyro_sim.model import output
from gyro_sim.model.emulator import Emulator, Readings
from gyro_sim.model.params import Config, STANDARD_GRAVITY

#: Samples per call of Emulator.run in a long record (a progress report each).
CHUNK = 100_000
#: Settling before a record counts: this many rotor time constants 2 Q / w_t ...
SETTLE_ROTOR = 8
#: ... and this many periods of the readout filter's bandwidth.
SETTLE_FILTER = 8
#: The noise keys set to zero (or off) by :func:`noiseless`.
_QUIET = {'thermomechanical': False, 'pickoff': 0.0, 'rate_white': 0.0,
          'bias_instability': 0.0, 'rate_random_walk': 0.0, 'turn_on_bias': 0.0}


def noiseless(config: Config) -> Config:
    """Return ``config`` with every noise term off (same device, readout and temperature)."""
    return config.with_noise(**_QUIET)


def rotor_time(config: Config) -> float:
    """Return the rotor's time constant ``2 Q / w_t`` (s): how long the tilts take to settle."""
    return 2 * config.device.q_tilt / config.w_t


def settle_time(config: Config) -> float:
    """Time (s) a lab waits after a change before it reads: rotor and readout filter settled."""
    bandwidth = config.readout.bandwidth_hz
    return SETTLE_ROTOR * rotor_time(config) + (0.0 if bandwidth is None
                                                 else SETTLE_FILTER / bandwidth)


def rest_inputs(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Rates and specific forces (n x 3, SI) of a part lying flat and still: 1 g on E3."""
    f = np.zeros((n, 3))
    f[:, 2] = STANDARD_GRAVITY
    return np.zeros((n, 3)), f


def run(config: Config, t: np.ndarray, w: np.ndarray, f: np.ndarray,
        progress: Callable[[float], None] | None = None) -> Readings:
    """Run ``Emulator(config).run`` on the inputs (SI, n x 3), in chunks of ``CHUNK``."""
    emulator = Emulator(config)
    parts = []
    for start in range(0, len(t), CHUNK):
        stop = min(start + CHUNK, len(t))
        parts.append(emulator.run(t[start:stop], w[start:stop], f[start:stop]))
        if progress is not None:
            progress(stop / len(t))
    return Readings(*(np.concatenate(field) for field in zip(*parts)))


class Record(NamedTuple):
    """A record of the part at rest at its output data rate (SI), per sensed axis."""

    t: np.ndarray            # (n,) s, the output samples' instants (ends of their periods)
    rate: np.ndarray         # (n, 2) rad/s
    quadrature: np.ndarray   # (2,) rad, the mean quadrature (a record would be as long again)
    output_rate: float       # Hz
    input_rate: float        # Hz, the readings averaged into each output sample


def record(config: Config, duration: float, output_rate: float, oversampling: int,
           progress: Callable[[float], None] | None = None) -> Record:
    """
    Record the part still, 1 g on E3, for ``duration`` s at ``output_rate`` Hz.

    The emulator reads at ``oversampling * output_rate``; each output period's readings are
    averaged (:func:`gyro_sim.model.output.average`, ``output.decimation: average``). The
    record starts with the first whole period after :func:`settle_time`, as a lab starts its
    record after the warm-up. A part with its own output stage (``output.data_rate_hz``) is
    recorded through it instead (:func:`_staged_record`), at its own rate.
    """
    if oversampling < 1:
        raise ValueError(f'oversampling must be >= 1, got {oversampling!r}')
    if config.output.data_rate_hz is not None:
        return _staged_record(config, duration, oversampling, progress)
    period = 1.0 / output_rate
    input_rate = oversampling * output_rate
    skip = int(math.ceil(settle_time(config) * output_rate))
    periods = skip + int(round(duration * output_rate))
    per_chunk = max(1, CHUNK // oversampling)
    emulator = Emulator(config)
    rates, quadrature = [], np.zeros(2)
    # the reading at t = 0 opens the run; period k holds readings k M + 1 .. (k + 1) M
    first = 0
    for start in range(0, periods, per_chunk):
        stop = min(start + per_chunk, periods)
        i = np.arange(first, stop * oversampling + 1)
        first = stop * oversampling + 1
        w, f = rest_inputs(len(i))
        readings = emulator.run(i / input_rate, w, f)
        _, means = output.average(readings.t, np.hstack([readings.rate, readings.quadrature]),
                                  period)
        means = means[-(stop - start):][max(0, skip - start):]
        rates.append(means[:, :2])
        quadrature += means[:, 2:].sum(axis=0)
        if progress is not None:
            progress(stop / periods)
    return Record((skip + 1 + np.arange(periods - skip)) * period, np.concatenate(rates),
                  quadrature / (periods - skip), float(output_rate), float(input_rate))


def _staged_record(config: Config, duration: float, oversampling: int,
                   progress: Callable[[float], None] | None) -> Record:
    """
    :func:`record` of a part with an output stage: its samples, at its clock's rate.

    The model reads at ``oversampling`` times the part's rate and the stage makes the
    samples (decimation, high-pass, LSB after the decimation: ``docs/output.md``). The lab
    reads the part, not a bus: no latency, jitter or drops.
    """
    part = replace(config.output, latency_s=0.0, stamp_jitter_s=0.0, drop_probability=0.0)
    stage = output.Stage(part, config.readout.resolution, math.inf, config.noise.seed)
    output_rate = stage.clock_hz
    input_rate = oversampling * output_rate
    skip = int(math.ceil(settle_time(config) * output_rate))
    periods = skip + int(round(duration * output_rate))
    emulator = Emulator(output.reading_config(config))
    count = periods * oversampling + 2  # one input past the last instant
    t, rates, quadrature = [], [], []
    for start in range(0, count, CHUNK):
        i = np.arange(start, min(start + CHUNK, count))
        w, f = rest_inputs(len(i))
        rows = stage.split(np.round(i * 1e9 / input_rate).astype(np.int64), w, f)
        samples = stage.samples(rows, emulator.run(rows.t_ns * 1e-9, rows.w, rows.f)).readings
        t.append(samples.t)
        rates.append(samples.rate)
        quadrature.append(samples.quadrature)
        if progress is not None:
            progress(i[-1] / count)
    keep = slice(skip, periods)
    return Record(np.concatenate(t)[keep], np.concatenate(rates)[keep],
                  np.concatenate(quadrature)[keep].mean(axis=0), float(output_rate),
                  float(input_rate))
