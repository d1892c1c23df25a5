"""The numba decorators every kernel uses, the cheap matrix view of a buffer segment, and
:func:`runtime`, which keeps a constant argument from multiplying a kernel's compiles.

Numba compiles a kernel once per distinct argument *type*, and a constant integer or bool
passed from one kernel to another has its own type (``Literal[int](50)``), as has an
omitted default argument: each distinct constant at a call site compiles the callee (and
everything it calls) once more. Calls between kernels therefore pass every argument
explicitly and wrap constants in :func:`runtime`; tiny helpers are inlined by numba
(``inline="always"``) before typing, so they are never compiled per call site.
"""

from __future__ import annotations

import functools
import hashlib
import os
from pathlib import Path

from numba import njit, types
from numba.core import caching, config
from numba.core.imputils import impl_ret_borrowed
from numba.extending import intrinsic
from numba.np.arrayobj import make_array, populate_array

_KERNELS_DIR = Path(__file__).resolve().parent


@functools.cache
def _package_hash(stamps: tuple[tuple[str, float, int], ...]) -> bytes:
    """sha256 of every kernel module's source, in name order (memoised on their mtimes and
    sizes, so a file changed while the process runs is read again)."""
    h = hashlib.sha256()
    for name, _, _ in stamps:
        h.update(name.encode())
        h.update((_KERNELS_DIR / name).read_bytes())
    return h.digest()


def _kernel_files(directory: Path) -> list[Path]:
    return sorted(f for f in directory.glob("*.py") if f.name != "__init__.py")


def kernels_source_stamp(directory: Path = _KERNELS_DIR) -> bytes:
    """The cache stamp of every kernel: a hash of the whole package's source.

    Numba stamps a cached kernel with its own file only, but a kernel's cached machine code
    contains every kernel it calls, from other files: after a change to ``plant.py`` a
    cached ``loops.sampled_loop`` would still run the old ``plant_step``. With this stamp a
    change to any kernel module recompiles them all (as when they were one file).
    ``__init__.py`` is left out: it holds no kernel, only the table of names it re-exports,
    which no machine code contains."""
    if directory != _KERNELS_DIR:  # (a test's copy of the package)
        h = hashlib.sha256()
        for f in _kernel_files(directory):
            h.update(f.name.encode())
            h.update(f.read_bytes())
        return h.digest()
    files = _kernel_files(_KERNELS_DIR)
    return _package_hash(tuple((f.name, f.stat().st_mtime, f.stat().st_size) for f in files))


class _PackageStamp:
    """A cache locator mixin: kernels of this package take :func:`kernels_source_stamp`;
    any other function is left to numba's own locators."""

    @classmethod
    def from_function(cls, py_func, py_file):
        try:
            inside = Path(os.path.realpath(py_file)).parent == _KERNELS_DIR
        except (OSError, ValueError):
            inside = False
        return super().from_function(py_func, py_file) if inside else None

    def get_source_stamp(self):
        return kernels_source_stamp()


class _UserProvidedLocator(_PackageStamp, caching.UserProvidedCacheLocator):
    pass


class _InTreeLocator(_PackageStamp, caching.InTreeCacheLocator):
    pass


class _UserWideLocator(_PackageStamp, caching.UserWideCacheLocator):
    pass


# numba tries its locators in order; ours first, in the order of numba's own
for _loc in reversed((_UserProvidedLocator, _InTreeLocator, _UserWideLocator)):
    if _loc not in caching.CacheImpl._locator_classes:
        caching.CacheImpl._locator_classes.insert(0, _loc)

# error_model="numpy": a division by zero gives inf/nan (checked by the callers) instead of
# raising inside a compiled loop, and it lets loops vectorise.
_jit = njit(cache=True, error_model="numpy")
_pjit = njit(cache=True, error_model="numpy", parallel=True)


# inlined into its callers by numba itself, so that their loops are optimised together
_jit_inline = njit(cache=True, error_model="numpy", inline="always")


def interpreted_as(form):
    """A kernel decorator: the kernel itself, or ``form`` when numba's JIT is off
    (``NUMBA_DISABLE_JIT=1``: the kernels run as Python, the first answer of
    :mod:`stewart_dnn.cli.first_run`). ``form`` does the kernel's IEEE operations in the
    same order on numpy slices (each element's products and sums rounded as the compiled
    loop's scalars are) without a Python loop over the elements: for the few kernels whose
    element loops dominate the interpreted tick. ``tests/test_first_run.py`` compares the
    two ways' series to the bit."""
    def choose(kernel):
        return form if config.DISABLE_JIT else kernel
    return choose


if config.DISABLE_JIT:
    # NUMBA_DISABLE_JIT=1: the kernels run as Python over numpy arrays, the same operations
    # in the same order (the CLI's first answer on a machine whose cache is still cold,
    # :mod:`stewart_dnn.first_run`); an intrinsic has no Python form, so these two are what
    # they stand for.
    def _as_matrix(a, rows, cols):  # noqa: D103
        return a.reshape((rows, cols))

    def runtime(x):  # noqa: D103
        return x
else:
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

    @intrinsic
    def runtime(typingctx, x):
        """``x`` as an ordinary (non-literal) value of its type: ``f(a, runtime(50))`` compiles
        ``f`` for ``int64``, the one specialisation every call shares, where ``f(a, 50)`` would
        compile it for the literal 50. Free at run time (LLVM folds the constant back in)."""
        ty = types.unliteral(x)

        def codegen(context, builder, sig, args):
            return context.cast(builder, args[0], sig.args[0], sig.return_type)

        return ty(x), codegen


@_jit_inline
def _mat(a, rows, cols):
    """``a.reshape((rows, cols))`` for a 1-D C-contiguous slice of exactly ``rows · cols``
    entries (every buffer segment here is carved to its size), as a cheap view."""
    return _as_matrix(a, rows, cols)


@_jit_inline
def _copy1(dst, src):
    """``dst[:] = src`` for 1-D arrays of one length, as a plain loop: numba's slice
    assignment checks broadcasting and compiles the formatting of its error message into
    every caller (seconds of compile per signature)."""
    for i in range(dst.shape[0]):
        dst[i] = src[i]


@_jit_inline
def _copy2(dst, src):
    """``dst[:, :] = src`` for 2-D arrays of one shape (see :func:`_copy1`)."""
    for i in range(dst.shape[0]):
        for j in range(dst.shape[1]):
            dst[i, j] = src[i, j]
