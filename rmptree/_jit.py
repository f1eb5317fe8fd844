"""The hot path's compiled kernels: numba's ``njit`` with explicit signatures, cached on disk.

A kernel is compiled when its module is imported, not at its first call, so a control loop never waits for
the compiler: the first import after installing compiles them all (a few seconds, once; a message says so
when it takes more than a second), later imports read numba's cache (``__pycache__`` beside the source, or
numba's user cache folder when that is not writable).

Kernels are plain loops that read like their formulas; numba does not check bounds, so every caller checks
shapes before the call (the library's own errors, where the input enters). ``error_model="numpy"``: a
division by zero gives inf or NaN as numpy would (the tree's finiteness check names where), never a Python
exception from inside a kernel. Kernels release the GIL, so ``Tree.resolve_many`` runs its batch kernel on
every core from a few threads (numba's own parallel loops took ~25 s more to compile).
"""

from __future__ import annotations

import hashlib
import sys
import time
from pathlib import Path

from numba import njit, types

f8, i8 = types.float64, types.int64


def inputs(ndim: int, dtype=f8):
    """An input array type: any layout, read-only in the kernel (so read-only arrays are accepted too)."""
    return types.Array(dtype, ndim, "A", readonly=True)


def outputs(ndim: int, dtype=f8):
    """An array the kernel writes, any layout."""
    return types.Array(dtype, ndim, "A")


In1, In2, In3, Out1, Out2, Out3 = inputs(1), inputs(2), inputs(3), outputs(1), outputs(2), outputs(3)
Ints, OutInts = inputs(1, i8), outputs(1, i8)


def refresh_stale_caches(root: Path = Path(__file__).parent) -> bool:
    """Delete the package's numba cache files when any module defining kernels changed since they were made.

    numba keys a cached kernel on its own file only, so a kernel compiled into another (the compiled plan
    calls the leaves' kernels) would keep an edited callee's old code, or the old value of a constant it
    reads (the layouts' field indices, ``rmptree.layout``). The fingerprint of every such
    module's source lives in ``__pycache__/kernels.sha1``; an unwritable folder (an installed package:
    reinstalling renews every file anyway) is left as it is. Returns whether caches were deleted."""
    try:
        sources = sorted(
            p
            for p in root.rglob("*.py")
            if "@kernel(" in (text := p.read_text())
            or "@njit" in text
            or "..layout import" in text  # the layouts' field indices: constants in the kernels
            or p == root / "layout.py"
        )
        digest = hashlib.sha1()
        for path in sources:
            digest.update(str(path.relative_to(root)).encode() + path.read_bytes())
        stamp = root / "__pycache__" / "kernels.sha1"
        if stamp.is_file() and stamp.read_text() == digest.hexdigest():
            return False
        for stale in [*root.rglob("*.nbi"), *root.rglob("*.nbc")]:
            stale.unlink(missing_ok=True)
        stamp.parent.mkdir(exist_ok=True)
        stamp.write_text(digest.hexdigest())
        return True
    except OSError:
        return False


refresh_stale_caches()
_compiled = {"seconds": 0.0, "told": False}
NOTICE_AFTER = 1.0  # s of compiling in one process before the message


def contiguous(signature):
    """The signature with every array C-contiguous (loops over them compile to plain strides: ~1.5x faster)."""

    def c(t):
        return t.copy(layout="C") if isinstance(t, types.Array) else t

    return c(signature.return_type)(*map(c, signature.args))


def kernel(signature, inline: bool = False, fast: bool = False, shared: bool = False):
    """Compile the decorated function now (or read it from the cache) for ``signature`` (numba's types, e.g.
    ``f8(In1, f8)``; inputs read-only so that kept, read-only arrays pass); an ``inline`` one is compiled into
    the kernels that call it (its signature documents it). With ``fast``, also for its
    :func:`contiguous` form, which numba picks when every array is C-contiguous (the common case). A
    ``shared`` one is both: compiled into the kernels that call it (a map's or leaf's formula inside the
    compiled plan, without a call's cost) and now for ``signature`` (its Python class calls it). Kernels
    release the GIL (``nogil``): threads may run them side by side."""

    def compile_(fn):
        start = time.perf_counter()
        inlined = inline or shared
        options = dict(cache=True, error_model="numpy", inline="always" if inlined else "never", nogil=True)
        if shared:
            compiled = njit(signature, **options)(fn)
        elif inline:  # compiled into each kernel that calls it (and on its own only if called from Python)
            compiled = njit(**options)(fn)
        else:
            compiled = njit([contiguous(signature), signature] if fast else signature, **options)(fn)
        took = time.perf_counter() - start
        _compiled["seconds"] += took
        _compiled.setdefault("each", []).append((fn.__module__ + "." + fn.__name__, took))
        if _compiled["seconds"] > NOTICE_AFTER and not _compiled["told"]:
            _compiled["told"] = True
            print(
                "rmptree: compiling the hot path's kernels (once after installing; numba caches them) ...",
                file=sys.stderr,
                flush=True,
            )
        return compiled

    return compile_


def compile_seconds() -> float:
    """Seconds this process spent compiling or loading kernels so far."""
    return _compiled["seconds"]


def compile_times() -> list[tuple[str, float]]:
    """(kernel, seconds) of every kernel compiled or loaded in this process, in order."""
    return list(_compiled.get("each", []))
