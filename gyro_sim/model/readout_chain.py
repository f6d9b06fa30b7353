"""
The readout chain after demodulation (``../shared/MODEL.md`` section 9).

A Butterworth low-pass of ``readout.filter_order`` at ``readout.bandwidth_hz`` acts in
continuous time on the part's readings (the rates and the projected in-phase and quadrature
amplitudes: the readout is linear, so this is the filter on the demodulated amplitudes). It
is stepped at the demodulator's pace, not the input's: once per drive period in the full and
cubic models, once per internal step (at most 8 periods) of the slow flow, so that the
rotor's own noise above the input's Nyquist frequency is filtered, not aliased. Each step is
exact with the readings linear in between (first-order hold) and with the white noises
(pickoff, IEEE ``N``) through the filter: their increment has covariance
``Sigma - Phi Sigma Phi^T``. Without a filter the white noise is the step's average (an
integrating converter). The node then decimates to ``output_rate``, saturates at the range
and quantizes. Derivation: ``docs/noise.md``.
"""

from dataclasses import dataclass
import math
from typing import NamedTuple

import numpy as np

from gyro_sim.model import mat4, rng
from gyro_sim.model.jit import jit
from gyro_sim.model.layout import shaped
from gyro_sim.model.noise import cholesky
from gyro_sim.model.params import Config

#: Channels of the chain: rate 1, rate 2, in-phase 1, quadrature 1, in-phase 2, quadrature 2.
CHANNELS = 6
#: Interval lengths whose discretization a chain remembers (regular stamps repeat a few).
CACHE_SIZE = 16


@dataclass(frozen=True)
class Filter:
    """A unit-DC-gain Butterworth low-pass in state space, ``x' = A x + B u``, ``y = C x``."""

    a: np.ndarray       # n x n, 1/s
    b: np.ndarray       # (n,)
    c: np.ndarray       # (n,)
    sigma: np.ndarray   # n x n: stationary state covariance per unit two-sided input PSD
    poles: np.ndarray   # (n,) complex, rad/s


def butterworth(bandwidth_hz: float, order: int) -> Filter:
    """Analog Butterworth of ``order`` with its -3 dB point at ``bandwidth_hz``, in state space."""
    from scipy.linalg import solve_continuous_lyapunov  # scipy: only for a part with a filter
    from scipy.signal import butter, zpk2ss
    zeros, poles, gain = butter(order, 2 * math.pi * bandwidth_hz, analog=True, output='zpk')
    a, b, c, _ = zpk2ss(zeros, poles, gain)
    b, c = b[:, 0], c[0]
    sigma = solve_continuous_lyapunov(a, -np.outer(b, b))
    return Filter(a=a, b=b, c=c, sigma=sigma, poles=poles)


def chain_filter(config: Config) -> Filter | None:
    """Return the readout filter of ``config``, None without one."""
    r = config.readout
    return None if r.bandwidth_hz is None else butterworth(r.bandwidth_hz, r.filter_order)


def group_delay(config: Config) -> float:
    """Low-frequency group delay of the readout filter (s): ``sum(-Re(p) / |p|^2)``, poles p."""
    f = chain_filter(config)
    if f is None:
        return 0.0
    return float(np.sum(-f.poles.real / np.abs(f.poles) ** 2))


def noise_bandwidth(config: Config) -> float | None:
    """Equivalent noise bandwidth (Hz) of the filter: ``f_c (pi / 2n) / sin(pi / 2n)``."""
    r = config.readout
    if r.bandwidth_hz is None:
        return None
    x = math.pi / (2 * r.filter_order)
    return r.bandwidth_hz * x / math.sin(x)


class ChainViews(NamedTuple):
    """A chain's arrays, views into its one buffer (:func:`chain_views`); ``n``: the order."""

    a: np.ndarray         # (n, n) 1/s: the filter x' = A x + B u, y = C x
    b: np.ndarray         # (n,)
    c: np.ndarray         # (n,)
    sigma: np.ndarray     # (n, n) stationary state covariance per unit two-sided PSD
    white: np.ndarray     # (6, 6) the square root of the white noise's PSD matrix
    dc: np.ndarray        # (n,) the state per unit constant input
    root: np.ndarray      # (n, n) the Cholesky factor of sigma
    state: np.ndarray     # (6, n) the filter's state per channel
    prev: np.ndarray      # (6,) the last step's readings
    out: np.ndarray       # (6,) the last step's output
    settled: np.ndarray   # (1,) 1 once the first reading settled the filter
    cache_h: np.ndarray   # (CACHE_SIZE,) step lengths of the discretization cache
    cache: np.ndarray     # (CACHE_SIZE, n, 2n + 2) rows Phi | Gamma_0 | Gamma_1 | chol(Q)
    cursor: np.ndarray    # (1,) the cache's round-robin cursor
    scratch: np.ndarray   # (3, n + 2, n + 2)


@jit(inline=True)
def chain_views(buf, n):
    """
    Return the chain's arrays (:class:`ChainViews`) in its one buffer ``buf``, order ``n``.

    One buffer, so that a compiled kernel takes the chain as one argument.
    """
    k = CACHE_SIZE
    o1, o2, o3, o4, o5, o6, o7, o8, o9, o10, o11, o12, o13, o14, o15 = _offsets(n)
    return ChainViews(
        shaped(buf[:o1], (n, n)), buf[o1:o2], buf[o2:o3], shaped(buf[o3:o4], (n, n)),
        shaped(buf[o4:o5], (CHANNELS, CHANNELS)), buf[o5:o6], shaped(buf[o6:o7], (n, n)),
        shaped(buf[o7:o8], (CHANNELS, n)), buf[o8:o9], buf[o9:o10], buf[o10:o11],
        buf[o11:o12], shaped(buf[o12:o13], (k, n, 2 * n + 2)), buf[o13:o14],
        shaped(buf[o14:o15], (3, n + 2, n + 2)))


@jit(inline=True)
def _offsets(n):
    """Return the ends of :func:`chain_views`' fields in the buffer, for filter order ``n``."""
    k = CACHE_SIZE
    o1 = n * n
    o2 = o1 + n
    o3 = o2 + n
    o4 = o3 + n * n
    o5 = o4 + CHANNELS * CHANNELS
    o6 = o5 + n
    o7 = o6 + n * n
    o8 = o7 + CHANNELS * n
    o9 = o8 + CHANNELS
    o10 = o9 + CHANNELS
    o11 = o10 + 1
    o12 = o11 + k
    o13 = o12 + k * n * (2 * n + 2)
    o14 = o13 + 1
    o15 = o14 + 3 * (n + 2) * (n + 2)
    return o1, o2, o3, o4, o5, o6, o7, o8, o9, o10, o11, o12, o13, o14, o15


def chain_size(n: int) -> int:
    """Length of a chain's buffer for filter order ``n`` (the layout of :func:`chain_views`)."""
    return int(_offsets(n)[-1])


class Chain:
    """A run's readout chain: one buffer (:func:`chain_views`) and its filter order."""

    def __init__(self, order: int, buf: np.ndarray):
        self.order = order
        self.buf = buf

    @property
    def views(self) -> ChainViews:
        """The chain's arrays, views of ``buf`` (so that a copy of the chain stays whole)."""
        return chain_views(self.buf, self.order)


def new_chain(config: Config, white_psd: np.ndarray) -> Chain:
    """Return a chain for ``config`` whose white input noise has two-sided PSD ``white_psd``."""
    values, vectors = np.linalg.eigh(white_psd)
    f = chain_filter(config)
    n = 0 if f is None else config.readout.filter_order
    chain = Chain(n, np.zeros(chain_size(n)))
    # the symmetric square root: unique, where an eigenbasis is not (repeated eigenvalues of
    # an isotropic noise), so another machine's LAPACK draws the same noise
    v = chain.views
    v.white[:] = (vectors * np.sqrt(np.clip(values, 0.0, None))) @ vectors.T
    v.cache_h[:] = np.nan
    if f is not None:
        v.a[:], v.b[:], v.c[:], v.sigma[:] = f.a, f.b, f.c, f.sigma
        v.dc[:] = -np.linalg.solve(f.a, f.b)
        v.root[:] = np.linalg.cholesky(f.sigma)
    return chain


@jit
def _discretization(a, b, sigma, h, cache_h, cache, cursor, scratch):
    """Row of ``cache`` for step ``h``: ``Phi``, FOH input columns and ``chol(Q(h))``."""
    for i in range(cache_h.shape[0]):
        if cache_h[i] == h:
            return cache[i]
    i = int(cursor[0])
    cursor[0] = float((i + 1) % cache_h.shape[0])
    n = a.shape[0]
    m, out, tmp = scratch[0], scratch[1], scratch[2]
    # [[A h, B h, 0], [0, 0, 1], [0, 0, 0]]: exp gives Phi, the response to u0, to u1 - u0
    for r in range(n + 2):
        for s in range(n + 2):
            m[r, s] = 0.0
    for r in range(n):
        for s in range(n):
            m[r, s] = a[r, s] * h
        m[r, n] = b[r] * h
    m[n, n + 1] = 1.0
    term = np.empty((n + 2, n + 2))
    mat4.expm(m, 1.0, out, term, tmp)
    row = cache[i]
    for r in range(n):
        for s in range(n):
            row[r, s] = out[r, s]
        row[r, n] = out[r, n]
        row[r, n + 1] = out[r, n + 1]
    q = np.empty((n, n))
    for r in range(n):
        for s in range(n):
            acc = 0.0
            for k in range(n):
                for j in range(n):
                    acc += out[r, k] * sigma[k, j] * out[s, j]
            q[r, s] = sigma[r, s] - acc
    chol = np.empty((n, n))
    cholesky(q, chol)
    for r in range(n):
        for s in range(n):
            row[r, n + 2 + s] = chol[r, s]
    cache_h[i] = h
    return row


@jit(inline=True)
def step(u1, h, seed, index, sub, noisy, views, z):
    """
    Run the chain over one step of ``h`` s (step ``sub`` of interval ``index``) to ``u1``.

    The input runs linearly from ``prev`` (the last step's readings) to ``u1``; ``out`` gets
    the filtered readings (``views``: the chain, :func:`chain_views`). Exact for
    that input and for the white noise (``noisy``) through the filter; without a filter,
    ``u1`` (:func:`averaged_noise` adds the white noise averaged over the output's
    interval). The first call (``settled`` 0) puts the filter at its steady state for
    ``u1``, its noise stationary. ``z``: scratch of ``6 n`` normals.
    """
    steps(u1, 1, h, seed, index, sub, noisy, views, z)


@jit(inline=True)
def steps(u, rows, h, seed, index, sub, noisy, views, z):
    """
    :func:`step` over ``rows`` steps of ``h`` s each (steps ``sub``, ``sub + 1``, ...).

    ``u``: the inputs at their ends, row after row (``rows`` times the channels), in one
    call: a step of its own costs the views' reference counts, more than its arithmetic.
    """
    (a, b, c, sigma, white, dc, root, state, prev, out, settled, cache_h, cache, cursor,
     scratch) = views
    n = a.shape[0]
    channels = prev.shape[0]
    row, ready = cache[0], False  # the discretization of h, looked up on its first use
    x = scratch[0, 0, :n]
    for i in range(rows):
        u0 = i * channels
        if noisy and n > 0:
            rng.normals(seed, rng.FILTER, index, z[:channels * n], sub + i)
        if settled[0] == 0.0:
            settled[0] = 1.0
            for ch in range(channels):
                for r in range(n):
                    acc = dc[r] * u[u0 + ch]
                    if noisy:
                        for d in range(channels):
                            for q in range(r + 1):
                                acc += white[ch, d] * root[r, q] * z[d * n + q]
                    state[ch, r] = acc
        elif n > 0:
            if not ready:
                row, ready = _discretization(a, b, sigma, h, cache_h, cache, cursor, scratch), True
            for ch in range(channels):
                for r in range(n):
                    acc = row[r, n] * prev[ch] + row[r, n + 1] * (u[u0 + ch] - prev[ch])
                    for s in range(n):
                        acc += row[r, s] * state[ch, s]
                    if noisy:
                        for d in range(channels):
                            w = white[ch, d]
                            if w != 0.0:
                                for s in range(r + 1):
                                    acc += w * row[r, n + 2 + s] * z[d * n + s]
                    x[r] = acc
                for r in range(n):
                    state[ch, r] = x[r]
        for ch in range(channels):
            if n == 0:
                out[ch] = u[u0 + ch]
            else:
                y = 0.0
                for r in range(n):
                    y += c[r] * state[ch, r]
                out[ch] = y
            prev[ch] = u[u0 + ch]


@jit
def averaged_noise(readings, white, dt, seed, index, z):
    """Add to ``readings`` (6,) the white noise averaged over ``dt`` s (interval ``index``)."""
    rng.normals(seed, rng.FILTER, index, z[:6])
    root = math.sqrt(dt)
    for ch in range(6):
        acc = 0.0
        for d in range(6):
            acc += white[ch, d] * z[d]
        readings[ch] += acc / root
