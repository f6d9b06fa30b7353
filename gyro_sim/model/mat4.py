"""
Compiled small-matrix kernels (4 x 4 in the slow flow), allocation-free.

:func:`matmul` (``out = a b``), :func:`matvec` (``out = a x``), :func:`expm`
(``out = exp(factor a)`` by scaling and squaring) and :func:`expm_series` (the same from
``a``'s powers, packed once) write into arrays the caller provides, so
the compiled loops that call them allocate nothing. Every sum starts at 0.0 and runs in
index order: the callers' results depend on that order to the last bit. Used by
:mod:`gyro_sim.model.slow` (the integrating factor ``exp(L0 h)`` of its Lawson RK4,
``docs/model.md`` section 9) and :mod:`gyro_sim.model.stability` (products of transition
matrices, ``docs/stability.md``) on 4 x 4 matrices, and by :mod:`gyro_sim.model.readout_chain`
(the exact discretization of the readout filter) on square matrices of any small size.
"""

import math

import numpy as np

from gyro_sim.model.jit import jit

#: Most terms of the Taylor series of :func:`expm` after scaling (its norm is at most 1/4
#: then); it stops at the first term whose largest element is below ``EXPM_SMALL``, against
#: a sum whose diagonal is at least 3/4: the rest adds less than half an ulp of it.
EXPM_TERMS = 14
EXPM_SMALL = 2.0**-56


@jit(inline=True)
def matmul(a, b, out, scale=1.0):
    """
    ``out = a b scale`` of n x n matrices (``out`` must not be ``a`` or ``b``).

    Each element is ``sum * scale``; with the default it is exactly ``a b`` (``x * 1.0`` is
    ``x``, and the compiler drops it). Returns the largest ``|out|`` element, which a caller
    normalizing the product or ending a series needs (computed only where it is used).
    """
    big = 0.0
    size = a.shape[0]
    for m in range(size):
        for n in range(size):
            acc = 0.0
            for q in range(size):
                acc += a[m, q] * b[q, n]
            out[m, n] = acc * scale
            big = max(big, abs(out[m, n]))
    return big


@jit
def matvec(a, x, out):
    """``out = a x`` of an n x n matrix and an n-vector (``out`` must not be ``x``)."""
    size = a.shape[0]
    for m in range(size):
        acc = 0.0
        for n in range(size):
            acc += a[m, n] * x[n]
        out[m] = acc


@jit
def expm(a, factor, out, term, tmp):
    """``out = exp(factor a)`` of an n x n matrix; ``term``, ``tmp`` (n x n) are scratch."""
    size = a.shape[0]
    norm = 0.0
    for m in range(size):
        row = 0.0
        for n in range(size):
            row += abs(a[m, n] * factor)
        norm = max(norm, row)
    squarings = int(math.ceil(math.log2(norm / 0.25))) if norm > 0.25 else 0
    scale = factor * 0.5**squarings
    for m in range(size):
        for n in range(size):
            term[m, n] = 1.0 if m == n else 0.0
            out[m, n] = term[m, n]
    for i in range(1, EXPM_TERMS + 1):
        big = matmul(term, a, tmp, scale / i)
        for m in range(size):
            for n in range(size):
                term[m, n] = tmp[m, n]
                out[m, n] += tmp[m, n]
        if big < EXPM_SMALL:
            break
    for _ in range(squarings):
        matmul(out, out, tmp)
        for m in range(size):
            for n in range(size):
                out[m, n] = tmp[m, n]


#: Most terms of :func:`expm_series` a part packs (:func:`powers`).
SERIES_TERMS = 20
#: The largest norm of the matrix at which :func:`expm_series` sums its series.
SERIES_NORM = 0.5


def powers(a: np.ndarray, largest: float) -> tuple[np.ndarray, int, int]:
    """
    Return ``(a^k / k!`` for k < SERIES_TERMS, terms, squarings) for ``exp(factor a)``.

    For factors up to ``largest``: the squarings bring ``|factor a|`` (1-norm) to at most
    ``SERIES_NORM``, where ``terms`` terms leave less than ``EXPM_SMALL`` out.
    """
    size = a.shape[0]
    norm = float(np.abs(a).sum(axis=0).max()) * largest
    squarings = max(0, math.ceil(math.log2(norm / SERIES_NORM))) if norm > 0 else 0
    reduced, term, terms = norm * 0.5**squarings, 1.0, 1
    while term >= EXPM_SMALL * math.exp(-reduced) and terms < SERIES_TERMS:
        term *= reduced / terms
        terms += 1
    out = np.empty((SERIES_TERMS, size, size))
    out[0] = np.eye(size)
    for k in range(1, SERIES_TERMS):
        out[k] = out[k - 1] @ a / k
    return out, terms, squarings


@jit(inline=True)
def expm_series(a_powers, terms, squarings, factor, out, tmp):
    """
    ``out = exp(factor a)`` from :func:`powers`: Horner's sum at ``factor / 2^squarings``.

    ``a_powers`` (SERIES_TERMS, n, n), ``terms`` and ``squarings`` as :func:`powers` returns
    them for factors up to the largest ``factor`` given; ``tmp`` (n x n) scratch.
    """
    size = out.shape[0]
    x = factor * 0.5**squarings
    for m in range(size):
        for n in range(size):
            out[m, n] = a_powers[terms - 1, m, n]
    for k in range(terms - 2, -1, -1):  # the elements side by side: one vector operation
        for m in range(size):
            for n in range(size):
                out[m, n] = out[m, n] * x + a_powers[k, m, n]
    for _ in range(squarings):
        matmul(out, out, tmp)
        for m in range(size):
            for n in range(size):
                out[m, n] = tmp[m, n]
