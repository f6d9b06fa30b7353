"""
The part's output stage (``../shared/MODEL.md`` section 12): readings to output samples.

With ``output.data_rate_hz`` a digital part samples on its own clock: sample ``k`` at
``t_k = (k + 1) / (data_rate_hz (1 + clock_ppm 1e-6))`` after the first input, to the
nearest ns like the stamps (:meth:`Stage.instant_ns`). :meth:`Stage.split` adds the sample
instants to the inputs, interpolated linearly (the piecewise-linear input the emulator
assumes, :mod:`gyro_sim.model.inputs`), so the model runs to each instant; the emulator
reads every row (neither saturated nor quantized); :meth:`Stage.samples` makes the part's
samples of those readings, in this order: the decimation (:func:`integrate_and_dump`, or the
reading at ``t_k``), the high-pass, the range, the LSB (:func:`quantize`), then the stamp
(latency, jitter) and the bus (drops). The chain, stamps and delays: ``docs/output.md``.

:func:`average` is the same integrate and dump for readings taken at an even rate, as the
lab records them (:mod:`gyro_sim.lab.bench`). Averaging keeps the low-frequency noise
density of the readings and, unlike taking every M-th reading, does not fold the noise
between the output's Nyquist frequency and the input's into the output band.
"""

from dataclasses import replace
import math
from typing import Any, NamedTuple

import numpy as np

from gyro_sim.model import rng
from gyro_sim.model.jit import jit
from gyro_sim.model.params import Config, Output

#: Tolerance (in output periods) of the period a reading falls in: stamps that are whole
#: multiples of the input interval, computed in floating point, land in the right period.
PERIOD_TOLERANCE = 1e-6
#: The fault code's over-range bit (``emulator.FAULTS``: 1 contact, 2 over range).
OVER_RANGE = 2


@jit(inline=True)
def to_lsb(exact, resolution):
    """``exact`` (rad/s) rounded to the nearest whole LSB of ``resolution`` rad/s."""
    return round(exact / resolution) * resolution


@jit
def quantize(rate, resolution, carry):
    """
    Round ``rate`` (n, 2) rad/s in place to ``resolution``, the remainder carried on.

    ``carry`` (2,): the remainder so far, updated. The emulator's per-reading rule
    (``emulator._finish``): the output's integral stays within half an LSB of the exact one.
    A NaN rate (no reading yet) is left as it is and carries nothing.
    """
    for i in range(rate.shape[0]):
        for axis in range(rate.shape[1]):
            if math.isnan(rate[i, axis]):
                continue
            exact = rate[i, axis] + carry[axis]
            rate[i, axis] = to_lsb(exact, resolution)
            carry[axis] = exact - rate[i, axis]


@jit
def integrate_and_dump(values, weights, closes, acc, out):
    """
    Weighted means of ``values`` (n, m) over the runs of rows that ``closes`` ends.

    Row ``i`` adds ``weights[i] values[i]`` to the running sum ``acc[:m]`` and ``weights[i]``
    to ``acc[m]``; a row with ``closes[i]`` then writes ``acc[:m] / acc[m]`` to the next row
    of ``out`` and empties ``acc``. Sequential, with ``acc`` carried between calls: the same
    bits however the rows are split into calls. Returns the rows of ``out`` written.
    """
    m = values.shape[1]
    j = 0
    for i in range(values.shape[0]):
        w = weights[i]
        for c in range(m):
            acc[c] += w * values[i, c]
        acc[m] += w
        if closes[i]:
            for c in range(m):
                out[j, c] = acc[c] / acc[m]
                acc[c] = 0.0
            acc[m] = 0.0
            j += 1
    return j


def period_index(t: np.ndarray, period: float) -> np.ndarray:
    """Index ``k`` of the output period ``(k T, (k+1) T]`` each reading time ``t`` (s) is in."""
    return np.ceil(np.asarray(t, dtype=float) / period - PERIOD_TOLERANCE).astype(np.int64) - 1


def average(t: np.ndarray, values: np.ndarray,
            period: float) -> tuple[np.ndarray, np.ndarray]:
    """
    Integrate and dump: the mean of the readings within each output period (MODEL.md 12).

    ``t`` (n,) s, increasing; ``values`` (n, ...) the readings at those times; ``period`` (s)
    the output period ``T``. A reading at ``t`` belongs to the period ``(k T, (k+1) T]`` (the
    reading at a period's end closes it), so with readings every ``T / M`` s each period
    averages the M readings after its start, the rectangle rule of the period's integral:
    :func:`integrate_and_dump` with equal weights. Returns ``(t_out, means)``: the end
    ``(k+1) T`` of each period that holds readings and their mean. The caller passes whole
    periods (a partial one would average fewer readings).
    """
    if not period > 0 or not math.isfinite(period):
        raise ValueError(f'output period must be > 0 s, got {period!r}')
    t = np.asarray(t, dtype=float)
    values = np.asarray(values, dtype=float)
    if values.shape[:1] != t.shape:
        raise ValueError(f'{len(t)} times for {values.shape[0]} readings')
    if not len(t):
        return np.empty(0), np.empty((0,) + values.shape[1:])
    k = period_index(t, period)
    if np.any(np.diff(k) < 0):
        raise ValueError('reading times must increase')
    closes = np.r_[np.diff(k) > 0, True]
    flat = np.ascontiguousarray(values.reshape(len(t), -1))
    means = np.empty((int(closes.sum()), flat.shape[1]))
    integrate_and_dump(flat, np.ones(len(t)), closes, np.zeros(flat.shape[1] + 1), means)
    return (k[closes] + 1) * period, means.reshape((-1,) + values.shape[1:])


@jit
def _bus(seed, index, jitter, drop):
    """Each sample's standard normal stamp jitter and bus uniform, keyed by its index."""
    z = np.empty(1)
    for i in range(index.shape[0]):
        rng.normals(seed, rng.STAMP_JITTER, index[i], z)
        jitter[i] = z[0]
        drop[i] = rng.uniform(seed, rng.BUS_DROP, index[i])


def reading_config(config: Config) -> Config:
    """
    Return the configuration the emulator of ``config``'s part reads with.

    With the output stage (``output.data_rate_hz``) the LSB is the stage's, after the
    decimation: the readings are not quantized. Without it, ``config`` itself.
    """
    if config.output.data_rate_hz is None:
        return config
    return replace(config, readout=replace(config.readout, resolution=0.0))


class Rows(NamedTuple):
    """Inputs with the sample instants among them: what the emulator reads (m rows)."""

    t_ns: np.ndarray      # (m,) int64 ns since the time origin (model time: t_ns 1e-9 s)
    w: np.ndarray         # (m, 3) rad/s
    f: np.ndarray         # (m, 3) m/s^2
    sample: np.ndarray    # (m,) the index k of the sample each row is the instant of, -1 none
    inputs: np.ndarray    # (n,) the row of each input


class Samples(NamedTuple):
    """Samples the stage publishes during a call, in order (j of them)."""

    at: np.ndarray        # (j,) the input of the call each is published at
    index: np.ndarray     # (j,) k: the sample's index on the part's clock
    stamp_ns: np.ndarray  # (j,) int64 ns: its published stamp (on the inputs' clock)
    readings: Any         # the j samples, of the type of the readings given (emulator.Readings)


class Stage:
    """
    The output stage of one run, from its time origin (the first input it is given).

    ``output`` (a validated :class:`~gyro_sim.model.params.Output` with ``data_rate_hz``),
    ``resolution`` (rad/s per LSB, 0: none), ``rate_range`` (rad/s, settable), ``seed`` (the
    run's, for the jitter and the drops: streams of their own, keyed by the sample index).
    """

    def __init__(self, output: Output, resolution: float, rate_range: float, seed: int) -> None:
        if output.data_rate_hz is None:
            raise ValueError('the output stage needs output.data_rate_hz')
        self.output = output
        self.rate_range = rate_range
        self._resolution = resolution
        self._seed = int(seed)
        self._clock_hz = output.data_rate_hz * (1.0 + output.clock_ppm * 1e-6)
        self._latency_ns = round(output.latency_s * 1e9)
        self._bus_noise = output.stamp_jitter_s > 0 or output.drop_probability > 0
        self._k = 0                              # the next instant to insert
        self._next_ns = self.instant_ns(0)
        self._origin_ns: int | None = None      # the first input's stamp
        self._last: tuple | None = None         # the last input: ns since the origin, w, f
        self._last_row_ns: int | None = None    # the last row read
        self._acc: np.ndarray | None = None     # integrate_and_dump's running sum
        self._faults = 0                        # the period's faults so far (OR)
        self._carry = np.zeros(2)               # the LSB's remainder
        self._hp = None
        if output.high_pass_hz is not None:  # first order, on the part's nominal rate
            from scipy import signal  # here: scipy.signal takes ~1 s to import
            b, a = signal.butter(1, output.high_pass_hz, btype='highpass',
                                 fs=output.data_rate_hz)
            self._hp = (b, a, np.zeros((1, 2)))
        self._pending: Samples | None = None    # made, not yet available
        self._none: Samples | None = None       # no sample (the readings' type, empty)

    def instant_ns(self, k: int) -> int:
        """Sample ``k``'s instant: ns since the time origin, on the part's clock."""
        return round((k + 1) * 1e9 / self._clock_hz)

    @property
    def clock_hz(self) -> float:
        """The part's sample rate on the inputs' clock: ``data_rate_hz (1 + clock_ppm 1e-6)``."""
        return self._clock_hz

    @property
    def period_s(self) -> float:
        """The nominal output period (s)."""
        return 1.0 / self.output.data_rate_hz

    def split(self, t_ns: np.ndarray, w: np.ndarray, f: np.ndarray) -> Rows:
        """
        Return the inputs with the sample instants among them.

        ``t_ns`` (n,) int ns, increasing, ``w``, ``f`` (n, 3): the inputs; the instants'
        rates and forces are linear between them (from the last input given before on).
        """
        if self._origin_ns is None:
            self._origin_ns = int(t_ns[0])
        times, rates, forces, marks, inputs = [], [], [], [], []
        for i, t in enumerate((np.asarray(t_ns, dtype=np.int64) - self._origin_ns).tolist()):
            if self._last is not None:
                t0, w0, f0 = self._last
                while self._next_ns < t:
                    s = (self._next_ns - t0) / (t - t0)
                    times.append(self._next_ns)
                    rates.append(w0 + s * (w[i] - w0))
                    forces.append(f0 + s * (f[i] - f0))
                    marks.append(self._advance())
            inputs.append(len(times))
            times.append(t)
            rates.append(w[i])
            forces.append(f[i])
            marks.append(self._advance() if self._next_ns == t else -1)
            self._last = (t, w[i], f[i])
        return Rows(np.array(times, dtype=np.int64), np.array(rates).reshape(-1, 3),
                    np.array(forces).reshape(-1, 3), np.array(marks, dtype=np.int64),
                    np.array(inputs, dtype=np.int64))

    def _advance(self) -> int:
        """Move the clock to the next instant; return the index of the one passed."""
        k = self._k
        self._k += 1
        self._next_ns = self.instant_ns(self._k)
        return k

    def samples(self, rows: Rows, readings) -> Samples:
        """
        Return the samples available by the inputs of ``rows``, from ``readings`` of them.

        ``readings``: the emulator's of every row (``emulator.Readings``, unsaturated and
        unquantized). Each sample is made at its instant and published at the first input
        at or after ``t_k + latency_s``, unless the bus drops it.
        """
        closes = rows.sample >= 0
        made = self._make(rows, readings, closes)
        if made is None and self._pending is None:  # most inputs: none, nothing waiting
            if self._none is None:
                none = np.zeros(0, dtype=np.int64)
                self._none = Samples(none, none, none, readings.take(none))
            return self._none
        pending = self._pending if made is None else made if self._pending is None \
            else Samples(*(np.concatenate([a, b]) for a, b in zip(self._pending[:3], made[:3])),
                         type(readings)(*(np.concatenate([a, b]) for a, b in zip(
                             self._pending.readings, made.readings))))
        t_in = rows.t_ns[rows.inputs]
        available = pending.at  # made with their availability (ns) in place of the input
        at = np.searchsorted(t_in, available, side='left')
        now = at < len(t_in)
        if now.all():
            self._pending = None
            return Samples(at, pending.index, pending.stamp_ns + self._origin_ns,
                           pending.readings)
        self._pending = Samples(*(field[~now] for field in pending[:3]),
                                pending.readings.take(~now))
        return Samples(at[now], pending.index[now], pending.stamp_ns[now] + self._origin_ns,
                       pending.readings.take(now))

    def _make(self, rows: Rows, readings, closes: np.ndarray) -> Samples | None:
        """
        Make the samples whose instants ``rows`` reach, not yet released.

        ``at`` holds their availability and ``stamp_ns`` their stamp, both ns since the origin.

        None when ``rows`` reach no instant (the period's sums and faults carried on).
        """
        names = [name for name in readings._fields if name not in ('t', 'faults')]
        if self.output.decimation == 'average':
            values = np.hstack([getattr(readings, name).reshape(len(rows.t_ns), -1)
                                for name in names])
            if self._acc is None:
                self._acc = np.zeros(values.shape[1] + 1)
            previous = rows.t_ns[0] if self._last_row_ns is None else self._last_row_ns
            weights = np.empty(len(rows.t_ns))  # the interval (s) each row ends
            weights[0] = (rows.t_ns[0] - previous) * 1e-9
            np.multiply(rows.t_ns[1:] - rows.t_ns[:-1], 1e-9, out=weights[1:])
            self._last_row_ns = int(rows.t_ns[-1])
            out = np.empty((int(closes.sum()), values.shape[1]))
            integrate_and_dump(values, weights, closes, self._acc, out)
            faults = np.empty(len(out), dtype=np.int8)
            code, j = self._faults, 0
            for fault, close in zip(readings.faults.tolist(), closes.tolist()):
                code |= fault  # a sample's fault: any reading of its period faulted
                if close:
                    faults[j], code, j = code, 0, j + 1
            self._faults = code
            if not j:
                return None
            widths = [getattr(readings, name).shape[1] for name in names]
            fields = dict(zip(names, np.split(out, np.cumsum(widths)[:-1], axis=1)))
        else:
            if not closes.any():
                return None
            fields = {name: getattr(readings, name)[closes] for name in names}
            faults = readings.faults[closes].copy()
        rate = np.array(fields['rate'], dtype=float)
        if self._hp is not None and len(rate):
            b, a, zi = self._hp
            from scipy import signal  # loaded by __init__ already
            rate, zi = signal.lfilter(b, a, rate, axis=0, zi=zi)
            self._hp = (b, a, zi)
        over = np.abs(rate).max(axis=1, initial=0.0) > self.rate_range
        faults[over] |= OVER_RANGE
        np.clip(rate, -self.rate_range, self.rate_range, out=rate)
        if self._resolution:
            quantize(rate, self._resolution, self._carry)
        fields.update(rate=rate, faults=faults)
        instant_ns = rows.t_ns[closes]
        index = rows.sample[closes]
        fields['t'] = instant_ns * 1e-9
        samples = type(readings)(**fields)
        stamp_ns = instant_ns + self._latency_ns
        if self._bus_noise and len(index):
            jitter, drop = np.empty(len(index)), np.empty(len(index))
            _bus(self._seed, index, jitter, drop)
            stamp_ns = stamp_ns + np.rint(jitter * self.output.stamp_jitter_s * 1e9).astype(
                np.int64)
            kept = drop >= self.output.drop_probability
            return Samples((instant_ns + self._latency_ns)[kept], index[kept],
                           stamp_ns[kept], samples.take(kept))
        return Samples(instant_ns + self._latency_ns, index, stamp_ns, samples)
