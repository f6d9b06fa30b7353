"""The packed buffers' views (gyro_sim.model.layout): what the kernels read through them."""

import numpy as np
import pytest

from gyro_sim.model.jit import jit
from gyro_sim.model.layout import borrowed, layout, shaped, vector, view

BUF = layout('BUF', ('a', (3,)), ('m', (2, 2)))


@jit
def _scale_rows(a, k):
    """Multiply each row of ``a`` by ``k`` through its borrowed view, row views taken of it."""
    b = borrowed(a)
    for i in range(b.shape[0]):
        row = b[i]
        for j in range(row.shape[0]):
            row[j] *= k
    return b.shape[0] * 100 + b.shape[1]


@jit
def _fields(buf):
    """Return the sum of field ``a`` and the determinant of ``m``, read through views."""
    b = borrowed(buf)
    a, m = vector(b, BUF.a), view(b, BUF.m)
    return a[0] + a[1] + a[2], m[0, 0] * m[1, 1] - m[0, 1] * m[1, 0]


@pytest.mark.parametrize('columns', [slice(None), slice(None, None, 2)])
def test_borrowed_reads_and_writes_the_callers_array(columns):
    """The borrowed view has the array's data, shape and strides: C-ordered and strided."""
    base = np.arange(24.0).reshape(4, 6)
    expected = base.copy()
    expected[:, columns] *= 3.0
    a = base[:, columns]
    assert _scale_rows(a, 3.0) == a.shape[0] * 100 + a.shape[1]
    np.testing.assert_array_equal(base, expected)


def test_views_of_a_borrowed_buffer_name_its_fields():
    """``vector`` and ``view`` of a borrowed buffer read the layout's fields where they are."""
    buf = np.array([1.0, 2.0, 4.0, 3.0, 5.0, 7.0, 11.0, 0.5])  # past BUF.size: not read
    assert _fields(buf) == (7.0, 3.0 * 11.0 - 5.0 * 7.0)
    np.testing.assert_array_equal(shaped(buf[BUF.m.start:BUF.m.stop], (2, 2)),
                                  [[3.0, 5.0], [7.0, 11.0]])
