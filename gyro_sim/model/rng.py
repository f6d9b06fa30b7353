"""
Counter-based random numbers: Philox4x32-10, a pure function of (key, counter).

Every stochastic term of the model draws its normals from :func:`normals`, keyed by the
configuration's seed and the term's stream, and counted by the input interval (or the full
model's demodulation grid point): so the noise does not depend on how a run is split into
calls, and a replay of the same inputs with the recorded seed reproduces a noisy recording.
Philox4x32-10 (Salmon, Moraes, Dror & Shaw, SC11 2011, the Random123 library) is checked
against its published known-answer vectors (test/test_noise.py); normals by Box-Muller on
53-bit uniforms. Everything stays below 2^64, so the compiled and the Python path agree.
"""

import math

import numpy as np

from gyro_sim.model.jit import jit

_M0 = 0xD2511F53
_M1 = 0xCD9E8D57
_W0 = 0x9E3779B9
_W1 = 0xBB67AE85
_MASK = 0xFFFFFFFF
_ROUNDS = 10

# Streams: one per stochastic term, so that switching one on does not move the others.
THERMO_TILT = 1     # Brownian torques on the tilts
THERMO_BOUNCE = 2   # Brownian force on the bounce
PICKOFF = 3         # pickoff noise on the measured tilts
RATE_WHITE = 4      # IEEE white rate noise N
BIAS_INSTABILITY = 5  # IEEE bias instability B
RATE_RANDOM_WALK = 6  # IEEE rate random walk K
TURN_ON = 7         # turn-on bias, drawn once per run
FILTER = 8          # the white noises through the readout filter
STAMP_JITTER = 9    # the output stage's stamp jitter, per output sample
BUS_DROP = 10       # the output stage's lost samples, per output sample
VIBRATION = 11      # the random vibration's realization on the full and cubic models' grid
VIBRATION_ENVELOPE = 12  # the slow model's drive-band forcing by the random vibration
DRIVE_LOOP = 13     # the drive loop's amplitude and phase noise, per drive period
WINDOW_PICKOFF = 14  # the slow model's pickoff noise on force rebalance's window, per period


@jit(inline=True)
def philox4x32(c0, c1, c2, c3, k0, k1):
    """Philox4x32-10 of counter ``(c0..c3)`` and key ``(k0, k1)`` (32-bit words): 4 words."""
    for _ in range(_ROUNDS):
        p0 = np.uint64(_M0) * np.uint64(c0)
        p1 = np.uint64(_M1) * np.uint64(c2)
        c0, c1, c2, c3 = ((p1 >> np.uint64(32)) ^ np.uint64(c1) ^ np.uint64(k0),
                          p1 & np.uint64(_MASK),
                          (p0 >> np.uint64(32)) ^ np.uint64(c3) ^ np.uint64(k1),
                          p0 & np.uint64(_MASK))
        k0 = (np.uint64(k0) + np.uint64(_W0)) & np.uint64(_MASK)
        k1 = (np.uint64(k1) + np.uint64(_W1)) & np.uint64(_MASK)
    return np.uint64(c0), np.uint64(c1), np.uint64(c2), np.uint64(c3)


@jit(inline=True)
def normal_pair(seed, stream, index, block=0, sub=0):
    """
    Return the two standard normals of block ``block`` of ``(seed, stream, index, sub)``.

    Key: the seed's two 32-bit halves with the stream in the high one; counter: ``index``'s
    halves, the block number and ``sub`` (a step within the interval). Two 53-bit uniforms
    of one Philox block, Box-Muller.
    """
    seed = np.uint64(seed)
    k0 = seed & np.uint64(_MASK)
    k1 = ((seed >> np.uint64(32)) ^ (np.uint64(stream) << np.uint64(24))) & np.uint64(_MASK)
    index = np.uint64(index)
    w0, w1, w2, w3 = philox4x32(index & np.uint64(_MASK), index >> np.uint64(32),
                                np.uint64(block), np.uint64(sub), k0, k1)
    u1 = ((w0 << np.uint64(32)) | w1) >> np.uint64(11)
    u2 = ((w2 << np.uint64(32)) | w3) >> np.uint64(11)
    # u1 in (0, 1], u2 in [0, 1): 53-bit resolution
    r = math.sqrt(-2.0 * math.log((float(u1) + 1.0) * 2.0**-53))
    theta = 2.0 * math.pi * float(u2) * 2.0**-53
    return r * math.cos(theta), r * math.sin(theta)


@jit
def normals(seed, stream, index, out, sub=0):
    """
    Fill ``out`` with standard normals that depend on ``(seed, stream, index, sub)`` only.

    Pairs of :func:`normal_pair`, block after block; an odd count drops the last sine.
    """
    n = out.shape[0]
    for block in range((n + 1) // 2):
        z0, z1 = normal_pair(seed, stream, index, block, sub)
        out[2 * block] = z0
        if 2 * block + 1 < n:
            out[2 * block + 1] = z1


@jit
def uniform(seed, stream, index):
    """Return a uniform in [0, 1) (53 bits) that depends on ``(seed, stream, index)`` only."""
    seed = np.uint64(seed)
    k0 = seed & np.uint64(_MASK)
    k1 = ((seed >> np.uint64(32)) ^ (np.uint64(stream) << np.uint64(24))) & np.uint64(_MASK)
    index = np.uint64(index)
    w0, w1, _, _ = philox4x32(index & np.uint64(_MASK), index >> np.uint64(32), np.uint64(0),
                              np.uint64(0), k0, k1)
    return float(((w0 << np.uint64(32)) | w1) >> np.uint64(11)) * 2.0**-53
