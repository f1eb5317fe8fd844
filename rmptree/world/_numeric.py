"""The numpy forms the world's kernels share: row dots, stacked matrix-vector products, bare reductions, the
pairs of a mask.

A leaf of the package (it imports nothing of rmptree), so that every other module of ``rmptree.world`` can
use it without an import circle. The forms are chosen for speed on the small arrays of a query (a few dozen
to a few thousand rows of 3): numpy's gufuncs where it has them, explicit einsum subscripts otherwise.
"""

from __future__ import annotations

import numpy as np

# The reductions without ndarray.min/max/sum's Python wrapper (~0.5 µs a call less).
reduce_min = np.minimum.reduce
reduce_max = np.maximum.reduce
reduce_sum = np.add.reduce


def pairs_of(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(rows, columns) of the True entries of a C-contiguous 2-D mask, row-major: np.nonzero on the flat
    view and one divmod, ~5x faster than np.nonzero's 2-D form on a mostly False (K, N) mask."""
    return np.divmod(mask.reshape(-1).nonzero()[0], mask.shape[1])


# numpy ≥ 2 has gufuncs for row dots and stacked matrix-vector products, ~2x faster than einsum on the
# (M, 3) rows of a query; older numpy uses einsum forms.
if hasattr(np, "vecdot"):

    def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Σᵢ aᵢbᵢ over the last axis of two arrays of one shape."""
        return np.vecdot(a, b)

else:  # pragma: no cover - numpy < 2
    _DOT = {1: "i,i->", 2: "mi,mi->m", 3: "nki,nki->nk"}  # explicit subscripts: ~2x faster than an ellipsis

    def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Σᵢ aᵢbᵢ over the last axis of two arrays of one shape."""
        return np.einsum(_DOT[a.ndim], a, b)


if hasattr(np, "matvec"):
    matvec = np.matvec  # (M, i, j) @ (M, j) → (M, i)

    def vecmat(x: np.ndarray, A: np.ndarray) -> np.ndarray:
        """(M, i) @ (M, i, j) → (M, j): np.matvec on the transposed view is ~1.5x faster than np.vecmat
        (numpy 2.3)."""
        return np.matvec(A.swapaxes(-1, -2), x)

else:  # pragma: no cover - numpy < 2.2

    def matvec(A: np.ndarray, x: np.ndarray) -> np.ndarray:
        """(M, i, j) @ (M, j) → (M, i)."""
        return np.einsum("...ij,...j->...i", A, x)

    def vecmat(x: np.ndarray, A: np.ndarray) -> np.ndarray:
        """(M, i) @ (M, i, j) → (M, j)."""
        return np.einsum("...i,...ij->...j", x, A)
