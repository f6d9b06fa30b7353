"""
Compiled small-matrix kernels (4 x 4 in the slow flow), allocation-free.

:func:`matmul` (``out = a b``), :func:`matvec` (``out = a x``) and :func:`expm`
(``out = exp(factor a)`` by scaling and squaring) write into arrays the caller provides, so
the compiled loops that call them allocate nothing. Every sum starts at 0.0 and runs in
index order: the callers' results depend on that order to the last bit. Used by
:mod:`gyro_sim.model.slow` (the integrating factor ``exp(L0 h)`` of its Lawson RK4,
``docs/model.md`` section 9) and :mod:`gyro_sim.model.stability` (products of transition
matrices, ``docs/stability.md``) on 4 x 4 matrices, and by :mod:`gyro_sim.model.readout_chain`
(the exact discretization of the readout filter) on square matrices of any small size.
"""

import math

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
