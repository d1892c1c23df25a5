"""The numba decorators every kernel uses, and the cheap matrix view of a buffer segment."""

from __future__ import annotations

from numba import njit, types
from numba.core.imputils import impl_ret_borrowed
from numba.extending import intrinsic
from numba.np.arrayobj import make_array, populate_array

# error_model="numpy": a division by zero gives inf/nan (checked by the callers) instead of
# raising inside a compiled loop, and it lets loops vectorise.
_jit = njit(cache=True, error_model="numpy")
_pjit = njit(cache=True, error_model="numpy", parallel=True)


# inlined into its callers by numba itself, so that their loops are optimised together
_jit_inline = njit(cache=True, error_model="numpy", inline="always")


@intrinsic
def _as_matrix(typingctx, a, rows, cols):
    """A ``(rows, cols)`` C-contiguous view of the 1-D C-contiguous ``a``, built directly:
    numba's general ``reshape`` costs ~40 ns a call, and a tick takes some thirty views of
    its buffers. The caller guarantees ``a.size == rows · cols`` (:func:`_mat`)."""
    if not (isinstance(a, types.Array) and a.ndim == 1 and a.layout == "C"
            and isinstance(rows, types.Integer) and isinstance(cols, types.Integer)):
        return None

    def codegen(context, builder, sig, args):
        ary = make_array(sig.args[0])(context, builder, args[0])
        n = context.cast(builder, args[1], sig.args[1], types.intp)
        m = context.cast(builder, args[2], sig.args[2], types.intp)
        out = make_array(sig.return_type)(context, builder)
        populate_array(out, data=ary.data, shape=[n, m],
                       strides=[builder.mul(m, ary.itemsize), ary.itemsize],
                       itemsize=ary.itemsize, meminfo=ary.meminfo, parent=ary.parent)
        return impl_ret_borrowed(context, builder, sig.return_type, out._getvalue())

    return a.copy(ndim=2, layout="C")(a, rows, cols), codegen


@_jit
def _mat(a, rows, cols):
    """``a.reshape((rows, cols))`` for a 1-D C-contiguous slice of exactly ``rows · cols``
    entries (every buffer segment here is carved to its size), as a cheap view."""
    return _as_matrix(a, rows, cols)
