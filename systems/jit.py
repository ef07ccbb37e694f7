"""The one compile policy of the project's numba kernels (the float hot paths beside their generic code).

Every kernel function is decorated with :func:`kernel`: numba's nopython mode with the on-disk cache
(``__pycache__`` beside the source, or ``NUMBA_CACHE_DIR``; numba falls back to a per-user cache folder
when the installed package is read-only), no fast-math (the kernels reproduce the generic functions to
rounding). A function called from Python states its argument types, ``@kernel((IN1, IN2, F8, OUT1))``:
at its first call (from Python or from another kernel) it compiles exactly those versions, or loads them
from the cache on every later run, and no call starts another compilation. Numba otherwise compiles a
new machine-code version for every combination of argument types it meets, and Drake hands out
read-only views of its vectors (``BasicVector.value()``) where other callers pass writable copies: the
ESKF correction was compiled twice (8.6 of the 51 CPU s a first ESKF mission spent compiling), the
series helpers once per constant row index. Arrays a kernel only reads are stated read-only
(:data:`IN1` ...), which writable arrays convert to at no cost; arrays it writes are :data:`OUT1` ...
A call with other types (a float32 or strided array) raises numba's ``TypeError: No matching
definition`` instead of compiling. Pieces called only by other kernels may stay lazy, ``@kernel(inner=True)``:
compiled inside the first kernel that calls them (once per argument types; no Python entry point) and cached
for the next caller, never touched on a run whose callers load from the cache.

Compile time (a first run compiles every kernel it meets) grows with the operations numba types and
lowers and with the versions it compiles: the kernels write element-wise arithmetic as loops rather than
array expressions or slice assignments (the same arithmetic; no shape-error and string-formatting code),
and multiply matrices through :func:`mm`, :func:`mm_t`, :func:`t_mm` and :func:`mv` (one version each).

A cached kernel holds the machine code of the kernels it calls, in whatever file: its cache entry is keyed
by the bytes of every source file of its call tree (:class:`_Cache`), so an edit of a called kernel
recompiles its callers instead of loading their old code (numba alone keys by the kernel's own file).
"""

from __future__ import annotations

import functools
import hashlib
import types as pytypes
from pathlib import Path

import numpy as np
from numba import njit, types
from numba.core import typeinfer
from numba.core.caching import FunctionCache
from numba.core.dispatcher import Dispatcher
from numba.core.registry import CPUDispatcher

F8 = types.float64
"""A float (Python float or ``np.float64``)."""
I8 = types.int64
"""An integer (also what a constant integer argument converts to, instead of one version per value)."""
BOOL = types.boolean
IN1, IN2, IN3 = (types.Array(F8, n, "C", readonly=True) for n in (1, 2, 3))
"""C-contiguous float arrays (1, 2, 3 dimensions) the kernel only reads (writable ones are accepted too)."""
OUT1, OUT2 = (types.Array(F8, n, "C") for n in (1, 2))
"""C-contiguous float arrays the kernel writes."""
INT_IN1 = types.Array(I8, 1, "C", readonly=True)
"""A C-contiguous int64 array the kernel only reads."""
NONE = types.Omitted(None)
"""An optional argument left out (its default ``None``)."""


class _Stated(CPUDispatcher):
    """A dispatcher that compiles (or loads) its stated signatures at its first use, then no other."""

    _stated: tuple = ()

    def _compile_stated(self):
        with typeinfer.register_dispatcher(self):
            for signature in self._stated:
                self.compile(signature)
        self.disable_compile()

    def _compile_for_args(self, *args, **kws):  # a call from Python that matched no compiled version
        if not self._can_compile:
            return super()._compile_for_args(*args, **kws)
        self._compile_stated()
        return self  # numba calls what this returns: now the stated versions (or numba's TypeError)

    def get_call_template(self, args, kws):  # a call from another kernel, being typed
        if self._can_compile:
            self._compile_stated()
        return super().get_call_template(args, kws)


class _Cache(FunctionCache):
    """numba's on-disk cache, its entries also keyed by the source files of every kernel the function calls.

    numba keys a cached kernel by its own file only, and its machine code holds the code of the kernels it
    calls: after an edit of a called kernel in another file it would load the old code. Here an entry is found
    only while the files of the whole call tree (:func:`call_tree_files`) hold the same bytes.
    """

    def _index_key(self, sig, codegen):
        return (*super()._index_key(sig, codegen), _digest(self._py_func))


def _digest(fn) -> str:
    return hashlib.sha256("".join(_file_digest(p) for p in sorted(call_tree_files(fn))).encode()).hexdigest()


@functools.cache
def _file_digest(path: str) -> str:
    """The digest of a source file's bytes (read once per process)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def call_tree_files(fn) -> set:
    """The source files of ``fn`` and of every kernel it calls, directly or through others (by the names its code
    reads from its module: a kernel, or a module and the kernel attribute it reads)."""
    files, seen, todo = set(), set(), [fn]
    while todo:
        f = todo.pop()
        if f in seen:
            continue
        seen.add(f)
        files.add(f.__code__.co_filename)
        names = _names(f.__code__)
        for name in names:
            obj = f.__globals__.get(name)
            if isinstance(obj, pytypes.ModuleType):
                todo.extend(a.py_func for a in (getattr(obj, n, None) for n in names) if isinstance(a, Dispatcher))
            elif isinstance(obj, Dispatcher):
                todo.append(obj.py_func)
    return files


def _names(code) -> set:
    names = set(code.co_names)
    for const in code.co_consts:
        if isinstance(const, pytypes.CodeType):
            names |= _names(const)
    return names


def kernel(*signatures, inner: bool = False, inline: bool = False):
    """Compile a function with the project's numba policy: for the argument-type tuples ``signatures`` (return
    types inferred) at its first use, or per call types when none are given. ``inner``: called only by other
    kernels, never from Python, so numba builds no Python entry point for it (the argument unboxing and
    result boxing it would compile, and cache, for every version). ``inline``: a piece its one or two callers
    take into their own code (numba's IR inlining): it is typed with them instead of being compiled, optimised
    and emitted on its own and then again inside each caller's machine code (numba links the code of every
    kernel a kernel calls into its own). Worth it for the middle pieces of a deep call tree; tiny pieces called
    from many places compile faster on their own."""
    options = dict(_INNER) if inner else {}
    if inline:
        options["inline"] = "always"

    def decorate(fn):
        if signatures:
            dispatcher = _Stated(py_func=fn, locals={}, targetoptions={"nopython": True, **options})
            dispatcher._stated = signatures
        else:
            dispatcher = njit(**options)(fn)
        dispatcher._cache = _Cache(fn)  # what numba's cache=True sets, keyed by the call tree's files
        return dispatcher
    return decorate


_INNER = {"no_cpython_wrapper": True, "no_cfunc_wrapper": True}


A_IN1, A_IN2 = (types.Array(F8, n, "A", readonly=True) for n in (1, 2))
"""Float arrays of any layout (slices) the kernel only reads."""
A_OUT1, A_OUT2 = (types.Array(F8, n, "A") for n in (1, 2))
"""Float arrays of any layout (slices) the kernel writes."""


@kernel((A_OUT1, A_IN1))
def assign1(dst, src):
    """``dst[:] = src`` (1-D, same length) element by element: numba's slice assignment compiles its shape
    error message (string formatting, about 5 s on a first run) into every kernel that uses it. One version
    for every layout (slices of C arrays are ``A``)."""
    for i in range(dst.shape[0]):
        dst[i] = src[i]


@kernel((A_OUT2, A_IN2))
def assign2(dst, src):
    """``dst[:, :] = src`` (2-D, same shape) element by element (see :func:`assign1`)."""
    for i in range(dst.shape[0]):
        for j in range(dst.shape[1]):
            dst[i, j] = src[i, j]


# The matrix products of the kernels: numba compiles ``@`` (BLAS gemm/gemv through numba's ``np.dot(a, b)``,
# which allocates and calls ``np.dot(a, b, out)``) once per combination of operand types it meets (layout,
# read-only): nine versions in the ESKF alone. Through these four, one version each of ``np.dot(a, b, out)``:
# the BLAS call ``@`` makes on the same operands, so the same bits.


@kernel((IN2, IN2), inner=True)
def mm(a, b):
    """``a @ b`` (C-contiguous matrices)."""
    out = np.empty((a.shape[0], b.shape[1]))
    return np.dot(a, b, out)


@kernel((IN2, IN2), inner=True)
def mm_t(a, b):
    """``a @ b.T``."""
    out = np.empty((a.shape[0], b.shape[0]))
    return np.dot(a, b.T, out)


@kernel((IN2, IN2), inner=True)
def t_mm(a, b):
    """``a.T @ b``."""
    out = np.empty((a.shape[1], b.shape[1]))
    return np.dot(a.T, b, out)


@kernel((IN2, IN1), inner=True)
def mv(a, x):
    """``a @ x`` (matrix times vector)."""
    out = np.empty(a.shape[0])
    return np.dot(a, x, out)
