"""
Packed buffers with named fields, declared once as a table of names and shapes.

A compiled kernel takes few arguments: a part's constants, or a run's state, in one float
array each. :func:`layout` turns a table ``(name, shape), ...`` into a named tuple of
fields (:class:`Field`: offsets in the buffer, in the table's order), whose ``size`` is the total;
numba reads such a module-level tuple as a compile-time constant, so a kernel names a field
(``view(buf, STATE.x)``) instead of counting offsets, and the host side uses the same table.
"""

from collections import namedtuple
import math
from typing import Any, NamedTuple

from gyro_sim.model.jit import jit, numba


class Field(NamedTuple):
    """One field of a packed buffer: ``buf[start:stop]`` holds an array of ``shape``."""

    start: int
    stop: int
    shape: tuple[int, ...]   # () for a scalar


def layout(name: str, *fields: tuple[str, tuple[int, ...]]) -> Any:
    """
    Return the layout of ``fields`` (``(name, shape)`` pairs, packed in order).

    A named tuple ``name`` with one :class:`Field` per field and ``size``, the buffer's
    length (the fields end there; a buffer may carry more after it).
    """
    names = [field for field, _ in fields]
    if len(set(names)) != len(names) or 'size' in names:
        raise ValueError(f'{name}: field names must be unique and not "size": {names}')
    offset = 0
    values = []
    for _, shape in fields:
        length = math.prod(shape)
        values.append(Field(offset, offset + length, tuple(shape)))
        offset += length
    return namedtuple(name, [*names, 'size'])(*values, offset)


def shaped(a, shape):
    """
    Return the contiguous one-dimensional ``a`` as a C-ordered view of ``shape`` (same size).

    ``a.reshape(shape)``; compiled, the view is made in place, without the reshape's call
    into numba's runtime (about 30 ns, as much as a reading's arithmetic; the kernels make
    their views of the packed buffers on every call). The size is not checked there: the
    layouts (:func:`layout`, the chain's offsets) give it.
    """
    return a.reshape(shape)


def borrowed(a):
    """
    Return ``a`` for a kernel's use while its caller holds it: compiled, without an owner.

    Numba counts a reference to an array's owner each time a compiled function takes or
    passes on a view of it, an atomic add, in the hot loops too (docs/performance.md, "Views
    without an owner"); a view without an owner has nothing to count. Only for a kernel's
    own arguments, which the Python caller keeps alive during the call; no view of them may
    outlive it (the kernels return numbers).
    """
    return a


if numba is not None:
    from numba.core import cgutils, types
    from numba.core.imputils import impl_ret_borrowed
    from numba.extending import intrinsic, overload
    from numba.np.arrayobj import make_array, populate_array

    @intrinsic
    def _shaped(typingctx, a, shape):
        """:func:`shaped` in numba: ``a``'s data and memory owner with C strides of ``shape``."""
        if not (isinstance(a, types.Array) and a.ndim == 1 and a.layout == 'C'
                and isinstance(shape, types.BaseTuple)
                and all(isinstance(n, types.Integer) for n in shape)):
            return None
        result = a.copy(ndim=len(shape), layout='C')

        def codegen(context, builder, sig, args):
            source = make_array(a)(context, builder, args[0])
            out = make_array(result)(context, builder)
            intp = context.get_value_type(types.intp)
            dims = [builder.sext(n, intp) if n.type.width < intp.width else n
                    for n in cgutils.unpack_tuple(builder, args[1])]
            strides = [source.itemsize]
            for n in reversed(dims[1:]):
                strides.insert(0, builder.mul(strides[0], n))
            populate_array(out, data=source.data, shape=dims, strides=strides,
                           itemsize=source.itemsize, meminfo=source.meminfo,
                           parent=source.parent)
            return impl_ret_borrowed(context, builder, result, out._getvalue())

        return result(a, shape), codegen

    @intrinsic
    def _borrowed(typingctx, a):
        """:func:`borrowed` in numba: ``a``'s data, shape and strides, no owner, no parent."""
        if not isinstance(a, types.Array):
            return None

        def codegen(context, builder, sig, args):
            source = make_array(a)(context, builder, args[0])
            out = make_array(a)(context, builder)
            null = cgutils.get_null_value(out.meminfo.type)
            populate_array(out, data=source.data,
                           shape=cgutils.unpack_tuple(builder, source.shape),
                           strides=cgutils.unpack_tuple(builder, source.strides),
                           itemsize=source.itemsize, meminfo=null,
                           parent=cgutils.get_null_value(out.parent.type))
            return out._getvalue()

        return a(a), codegen

    @overload(borrowed)
    def _borrowed_overload(a):
        return lambda a: _borrowed(a)

    @overload(shaped)  # not inline='always': numba's inlining of it lost a store in a kernel
    def _shaped_overload(a, shape):
        return lambda a, shape: _shaped(a, shape)


@jit(inline=True)
def view(buf, field):
    """Return the array ``field`` of ``buf``: a view, in the field's shape."""
    return shaped(buf[field.start:field.stop], field.shape)


@jit(inline=True)
def vector(buf, field):
    """:func:`view` of a one-dimensional ``field``: a slice (compiled, free; a reshape is not)."""
    return buf[field.start:field.stop]

