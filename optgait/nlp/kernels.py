"""Compiled kernels of the banded interior point (C, ``kernels.c``, built once per machine).

- :class:`BandLdl`: symmetric banded LDL^T without pivoting;
- :func:`add_windows`, :func:`scale_symmetric`: the Newton matrix's band assembled from the
  node blocks, and scaled (each also in NumPy, without a compiler and as the tests'
  reference);
- :func:`folded_assemble`, :func:`augmented_assemble`: the interior point's Newton
  matrices (folded; augmented on fine grids) assembled and scaled in one call each, with
  the augmented matrix's copy for the backward-error check (:func:`backward_error_parts`,
  :func:`backward_error_columns`) and :func:`block_spread`, :func:`block_gather` for its
  right-hand sides and solutions;
- :func:`window_jy`: ``J y``, the rows' change along a step, from the nodes' window
  Jacobians (twice as fast as NumPy's batched product at 16,001 nodes), and
  :func:`row_steps`, the slack and multiplier steps that follow from it, in one pass;
- :func:`row_residuals`, :func:`accept_rows`, :func:`min_ratio`,
  :func:`affine_complementarity`, :func:`quotient_sum`, :func:`place`,
  :func:`rhs_weights`, :func:`scatter_rhs`, :func:`window_scatter`: the iteration's other
  passes over the rows and windows (residuals and their sums, the accepted step, the step
  ratio, the Newton right-hand side), one call each instead of several NumPy calls.

The compiled kernels round as the passes they replace, to the bit (the same operations in
the same order, ``-ffp-contract=off``, NumPy's pairwise summation reproduced where they
sum): the interior point's iterates move visibly with rounding, on fine grids most. Two
kernels older than that rule, :func:`add_windows` and :func:`window_jy`, sum in their own
order (not NumPy's), which the kernels built on them keep. ``J^T w`` stays in NumPy for
that reason (benchmarks/README.md, "Measurements behind the solver constants": in C with
one chain of additions per dot product it moved the 1 ms seed 002 walk from 19 to 24
iterations; with four chains, it moved a differential test's CoM by 1e-4 m).

The LDL^T is made for the augmented Newton matrices of :mod:`optgait.nlp.interior_point`,
``[[K0, S^T], [S, -I]]``. With ``K0`` positive definite such a matrix is quasi-definite and
has an LDL^T in any symmetric order (Vanderbei 1995), so no pivot search is needed and the
band keeps its width ``k``; ``K0`` may be only semi-definite (no regularisation), hence the
check of every pivot. LAPACK has no such routine: its banded LU (``gbtrf``) of the same
matrix needs a band ``2 kl + ku + 1`` rows wide for its row interchanges and several times
the flops. On the fine-grid seed 002 walk the LDL^T was several times faster than
``gbtrf`` and as backward stable on these matrices, although its multipliers grow large
(benchmarks/README.md, "Measurements behind the solver constants"). A zero or non-finite pivot
is reported (:class:`BandLdl` raises); the interior point then, or where the first solve's
backward error is large, refactorises the augmented matrix by LU. The same LDL^T
factorises the positive definite Newton matrices of coarser grids, where positive pivots
stand for a Cholesky factorisation.

The pivots' signs are the matrix's inertia (Sylvester's law), which the LU does not show.

The library is built with the C compiler into optgait's cache
(:func:`optgait.nlp.compiled.compile_source`); without a compiler :func:`available` is
False and callers keep LAPACK.
"""

from __future__ import annotations

import ctypes
import threading
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from optgait.linalg import address as _ptr
from optgait.nlp.compiled import compile_source

Array = NDArray[np.float64]

SOURCE = Path(__file__).with_name("kernels.c")

_lock = threading.Lock()
_library: ctypes.CDLL | None = None
_tried = False

_I, _P = ctypes.c_int64, ctypes.c_void_p
_SIGNATURES = {
    "optgait_band_ldlt": (_I, [_I, _I, _P, ctypes.POINTER(_I)]),
    "optgait_band_ldlt_solve": (None, [_I, _I, _P, _I, _P]),
    "optgait_band_symv": (None, [_I, _I, _P, _P, _P]),
    "optgait_band_add": (None, [_I, _I, _I, _I, _P, _I, _P, _P]),
    "optgait_band_scale": (None, [_I, _I, _P, _P]),
    "optgait_window_jy": (None, [_I, _I, _I, _I, _P, _P, _P]),
    "optgait_folded_assemble": (_I, [_I, _I, _I, _I, _I, _P, _I, _P, _P, _P, _P]),
    "optgait_block_spread": (None, [_I, _I, _I, _I, _P, _P, _P, _P]),
    "optgait_block_gather": (None, [_I, _I, _I, _I, _P, _P, _P]),
    "optgait_row_residuals": (None, [_I, _P, _P, _P, _P, _P, _P, _P, _P, _P, _P, _P]),
    "optgait_accept_rows": (None, [_I, _P, _P, _P, _P, ctypes.c_double, ctypes.c_double,
                                   ctypes.c_double, ctypes.c_double, _P, _P]),
    "optgait_min_ratio": (ctypes.c_double, [_I, _P, _P]),
    "optgait_affine_complementarity": (ctypes.c_double, [_I, _P, _P, _P, _P, ctypes.c_double,
                                                         ctypes.c_double, _P]),
    "optgait_quotient_sum": (ctypes.c_double, [_I, _P, _P, _P]),
    "optgait_place": (_I, [_I, _P, _P, _P, _I, _P]),
    "optgait_rhs_weights": (_I, [_I, _P, _P, _P, _P, _P, _P, _I, _P]),
    "optgait_scatter_rhs": (None, [_I, _I, _I, _P, _I, _P, _I, _P, _P]),
    "optgait_window_scatter": (None, [_I, _I, _I, _P, _I, _P]),
    "optgait_band_residual": (None, [_I, _I, _P, _P, _P, _P, _P]),
    "optgait_band_residual_columns": (None, [_I, _I, _P, _I, _P, _P, _P, _P]),
    "optgait_augmented_assemble": (ctypes.c_double, [_I, _I, _I, _I, _I, _I, _I, _P, _I, _P,
                                                     _I, _P, _I, _P, _P, _P, _P, _P, _P, _P,
                                                     _P]),
    "optgait_row_steps": (_I, [_I, _I, _I, _I, _P, _P, _I, _P, _P, _P, _P, _P, _P, _P, _P,
                                 _P]),
}


def _load() -> ctypes.CDLL | None:
    """The compiled kernels, built on first use (None when that is impossible)."""
    global _library, _tried
    with _lock:
        if not _tried:
            _tried = True
            try:
                path = compile_source(SOURCE.read_text(), "optgait_kernels")
                if path is not None:
                    lib = ctypes.CDLL(str(path))
                    for name, (restype, argtypes) in _SIGNATURES.items():
                        fun = getattr(lib, name)
                        fun.restype, fun.argtypes = restype, argtypes
                    _library = lib
            except (OSError, RuntimeError, AttributeError) as exc:
                warnings.warn(f"optgait: the banded kernels are not compiled, LAPACK and NumPy "
                              f"serve instead ({exc})", stacklevel=3)
        return _library


def available() -> bool:
    """Whether the compiled kernels can be used (compiling them now if needed)."""
    return _load() is not None


def _band_arg(band: Array, name: str) -> tuple[int, int]:
    """(n, k) of a lower band (n, k + 1) that the C code may read and write."""
    if (band.dtype != np.float64 or band.ndim != 2 or band.shape[1] < 1
            or not band.flags.c_contiguous or not band.flags.writeable):
        raise ValueError(f"{name}: a writeable C-contiguous float64 array (n, k + 1) with "
                         f"k >= 0 is needed, not {band.dtype} {band.shape}")
    return band.shape[0], band.shape[1] - 1


class BandLdl:
    """``M = L D L^T`` of a symmetric band matrix, factorised in place.

    The factor reads ``band`` in every solve: whoever owns the array must not refill it
    while the factor is in use.

    Args:
        band: The lower band by columns, C-contiguous (n, k + 1): ``band[j, d] = M[j + d, j]``
            (entries past the last row are ignored). Overwritten by the factors.

    Raises:
        np.linalg.LinAlgError: A pivot is zero or not finite (no factorisation without
            pivoting), or the kernels are not available.

    """

    def __init__(self, band: Array) -> None:
        lib = _load()
        if lib is None:
            raise np.linalg.LinAlgError("the banded LDL^T is not compiled")
        self.n, self.k = _band_arg(band, "band")
        self._lib, self.band = lib, band
        negative = _I(0)
        failed = lib.optgait_band_ldlt(self.n, self.k, _ptr(band), ctypes.byref(negative))
        if failed:
            raise np.linalg.LinAlgError(f"zero or non-finite pivot {failed - 1} in the banded "
                                        "LDL^T")
        self.negative = int(negative.value)
        """Negative pivots: the number of negative eigenvalues of ``M``."""

    def solve(self, rhs: Array) -> Array:
        """``M^-1 rhs`` for ``rhs`` (n,) or (n, r); a new array."""
        columns = np.array(rhs.reshape(self.n, -1).T, dtype=np.float64, order="C")
        return self.solve_columns(columns).T.reshape(rhs.shape)

    def solve_columns(self, columns: Array) -> Array:
        """``M^-1`` applied to each row of ``columns`` (r, n), in place; ``columns``."""
        if (columns.dtype != np.float64 or columns.ndim != 2 or columns.shape[1] != self.n
                or not columns.flags.c_contiguous or not columns.flags.writeable):
            raise ValueError(f"solve_columns: a writeable C-contiguous float64 array (r, "
                             f"{self.n}) is needed, not {columns.dtype} {columns.shape}")
        self._lib.optgait_band_ldlt_solve(self.n, self.k, _ptr(self.band),
                                          columns.shape[0], _ptr(columns))
        return columns


def _vector_arg(vector: Array, n: int, name: str) -> Array:
    """``vector`` as a C-contiguous float64 array, which must be of shape (n,)."""
    vector = np.ascontiguousarray(vector, dtype=np.float64)
    if vector.shape != (n,):
        raise ValueError(f"{name} of shape ({n},) is needed, not {vector.shape}")
    return vector


def symv(band: Array, x: Array, compiled: bool = True) -> Array:
    """``M x`` for the lower band (n, k + 1) of ``M`` and ``x`` (n,)."""
    n, k = _band_arg(band, "band")
    x = _vector_arg(x, n, "symv: x")
    lib = _load() if compiled else None
    if lib is not None:
        y = np.empty(n)
        lib.optgait_band_symv(n, k, _ptr(band), _ptr(x), _ptr(y))
        return y
    y = band[:, 0] * x
    for d in range(1, k + 1):
        y[d:] += band[:n - d, d] * x[:n - d]
        y[:n - d] += band[:n - d, d] * x[d:]
    return y


def backward_error_parts(band: Array, x: Array, b: Array) -> tuple[float, float, float]:
    """``max |M x - b|``, ``max |x|`` and ``max |b|`` for the lower band of ``M``, compiled.

    ``M x`` summed as :func:`symv` sums it; each a NaN where NumPy's ``max`` would give
    one, so the results equal ``np.max(np.abs(symv(band, x) - b))`` and the others.
    """
    lib = _load()
    if lib is None:
        raise RuntimeError("backward_error_parts: the kernels are not compiled")
    n, k = _band_arg(band, "band")
    x = _vector_arg(x, n, "backward_error_parts: x")
    b = _vector_arg(b, n, "backward_error_parts: b")
    y, out = np.empty(n), np.empty(3)
    lib.optgait_band_residual(n, k, _ptr(band), _ptr(x), _ptr(b),
                              _ptr(y), _ptr(out))
    return float(out[0]), float(out[1]), float(out[2])


def backward_error_columns(band: Array, x: Array, b: Array) -> list[tuple[float, float, float]]:
    """:func:`backward_error_parts` of each row of ``x`` (r, n) against that of ``b``.

    The solutions in pairs, one pass over the band for both: their products' sums overlap
    in the CPU, where one solution's waits on each addition (less time than two calls,
    benchmarks/README.md). The same numbers as one call per solution.
    """
    lib = _load()
    if lib is None:
        raise RuntimeError("backward_error_columns: the kernels are not compiled")
    n, k = _band_arg(band, "band")
    x = np.ascontiguousarray(x, dtype=np.float64)
    b = np.ascontiguousarray(b, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != n or b.shape != x.shape:
        raise ValueError(f"backward_error_columns: solutions and right-hand sides (r, {n}) "
                         f"are needed, not {x.shape} and {b.shape}")
    r = x.shape[0]
    y, out = np.empty((r, n)), np.empty((r, 3))
    lib.optgait_band_residual_columns(n, k, _ptr(band), r, _ptr(x), _ptr(b), _ptr(y),
                                      _ptr(out))
    return [(float(v[0]), float(v[1]), float(v[2])) for v in out]


def _pairs_arg(band: Array, pairs: NDArray[np.int64], values: Array, step: int,
               what: str) -> tuple[int, int, NDArray[np.int64], Array]:
    """(n, k) of ``band``, and ``pairs`` and ``values`` as the C code reads them.

    Checked to stay inside the band and the values (see :func:`add_windows`).
    """
    n, k = _band_arg(band, "band")
    values = np.ascontiguousarray(values, dtype=np.float64)
    pairs = np.ascontiguousarray(pairs, dtype=np.int64)
    n_nodes = values.shape[0]
    if pairs.ndim != 2 or pairs.shape[1] != 3 or values.ndim != 2:
        raise ValueError(f"{what}: pairs (P, 3) and values (N, E) are needed, not "
                         f"{pairs.shape} and {values.shape}")
    if len(pairs) and n_nodes and (
            pairs.min() < 0 or pairs[:, 1].max() > k or pairs[:, 2].max() >= values.shape[1]
            or (pairs[:, 0] + pairs[:, 1]).max() + (n_nodes - 1) * step >= n):
        raise ValueError(f"{what}: a pair reaches outside the band or the values")
    return n, k, pairs, values


def add_windows(band: Array, pairs: NDArray[np.int64], values: Array, step: int,
                compiled: bool = True) -> None:
    """Per-node values added into a lower band (n, k + 1), in place.

    Node ``j``'s value ``values[j, e]`` goes to ``band[c + j step, d]`` for each pair
    ``(c, d, e)`` of ``pairs`` (P, 3): the entry ``d`` below the diagonal in column
    ``c + j step``. Compiled where available (a loop that NumPy can only do as one strided
    addition per pair); every pair is checked to stay inside ``band`` and ``values`` first.
    """
    _, k, pairs, values = _pairs_arg(band, pairs, values, step, "add_windows")
    n_nodes = values.shape[0]
    lib = _load() if compiled else None
    if lib is not None:
        lib.optgait_band_add(n_nodes, step, k, len(pairs), _ptr(pairs),
                             values.shape[1], _ptr(values), _ptr(band))
        return
    span = step * n_nodes
    for col, d, entry in pairs.tolist():
        band[col:col + span:step, d] += values[:, entry]


def folded_assemble(band: Array, pairs: NDArray[np.int64], values: Array, step: int,
                    diagonal: Array) -> Array | None:
    """The Newton matrix of node blocks plus ``diagonal``, scaled to a unit diagonal, compiled.

    ``band`` zeroed, the values added as :func:`add_windows` adds them, ``diagonal`` (n)
    added to its diagonal; where that diagonal is positive everywhere, ``d = 1 /
    sqrt(diagonal)`` and ``band`` scaled by it on both sides (:func:`scale_symmetric`), the
    same passes in one call, equal to the bit. Returns ``d``, or None where an entry of the
    diagonal is not positive (or NaN; the band is then left unscaled).

    Raises:
        ValueError: A pair or an argument does not fit (nothing written).
        RuntimeError: The kernels are not compiled.

    """
    lib = _load()
    if lib is None:
        raise RuntimeError("folded_assemble: the kernels are not compiled")
    n, k, pairs, values = _pairs_arg(band, pairs, values, step, "folded_assemble")
    diagonal = _vector_arg(diagonal, n, "folded_assemble: diagonal")
    d = np.empty(n)
    if lib.optgait_folded_assemble(n, values.shape[0], step, k, len(pairs), _ptr(pairs),
                                   values.shape[1], _ptr(values), _ptr(diagonal),
                                   _ptr(d), _ptr(band)):
        return None
    return d


def scale_symmetric(band: Array, scale: Array, compiled: bool = True) -> None:
    """``M <- diag(scale) M diag(scale)`` for the lower band (n, k + 1) of ``M``, in place."""
    n, k = _band_arg(band, "band")
    scale = _vector_arg(scale, n, "scale_symmetric: scale")
    lib = _load() if compiled else None
    if lib is not None:
        lib.optgait_band_scale(n, k, _ptr(band), _ptr(scale))
        return
    for d in range(k + 1):
        band[:n - d, d] *= scale[:n - d] * scale[d:]


def window_jy(jac_t: Array, y: Array, nb: int, compiled: bool = True) -> Array:
    """``J_j y_j`` per node (n, m): the rows' change along ``y`` (n_vars,).

    Node j reads its window ``y[j nb .. j nb + width - 1]``; ``jac_t`` (n, width, m) are the
    nodes' transposed row Jacobians.
    """
    y = np.ascontiguousarray(y, dtype=np.float64)
    if jac_t.dtype != np.float64 or jac_t.ndim != 3 or not jac_t.flags.c_contiguous:
        raise ValueError(f"window_jy: C-contiguous float64 Jacobians (n, width, m) are "
                         f"needed, not {jac_t.dtype} {jac_t.shape}")
    n, width, m = jac_t.shape
    if y.ndim != 1 or nb < 1 or (n and (n - 1) * nb + width > len(y)):
        raise ValueError(f"window_jy: {n} windows of {width} every {nb} do not fit in a "
                         f"vector of shape {y.shape}")
    lib = _load() if compiled else None
    if lib is not None:
        out = np.empty((n, m))
        lib.optgait_window_jy(n, nb, width, m, _ptr(jac_t), _ptr(y),
                              _ptr(out))
        return out
    windows = np.lib.stride_tricks.sliding_window_view(y, width)[::nb][:n]
    return (windows[:, None, :] @ jac_t)[:, 0, :]


def row_steps(jac_t: Array, dy: Array, nb: int, index: NDArray[np.int64], sign: Array,
              rp: Array, lam: Array, s: Array, rc: Array,
              compiled: bool = True) -> tuple[Array, Array]:
    """The active rows' slack and multiplier steps along ``dy``, ``(ds, dl)``.

    Row ``e`` is entry ``index[e]`` of the flattened (n, m) node rows (strictly ascending);
    it changes by ``dc``, its entry of :func:`window_jy`, and ``ds = sign dc + rp``,
    ``dl = -(lam ds + rc) / s`` (the linearised slack form and complementarity). Compiled:
    one pass that reads only the Jacobians of nodes with active rows, with the same
    roundings as the NumPy passes.
    """
    if jac_t.dtype != np.float64 or jac_t.ndim != 3 or not jac_t.flags.c_contiguous:
        raise ValueError(f"row_steps: C-contiguous float64 Jacobians (n, width, m) are "
                         f"needed, not {jac_t.dtype} {jac_t.shape}")
    n, width, m = jac_t.shape
    index = np.ascontiguousarray(index, dtype=np.int64)
    k = len(index)
    if index.ndim != 1:
        raise ValueError(f"row_steps: a vector of row indices is needed, not {index.shape}")
    sign, rp, lam, s, rc = (_vector_arg(v, k, f"row_steps: {name}") for v, name in
                            ((sign, "sign"), (rp, "rp"), (lam, "lam"), (s, "s"), (rc, "rc")))
    lib = _load() if compiled else None
    if lib is None:
        if k and (index.min() < 0 or index.max() >= n * m or np.any(np.diff(index) <= 0)):
            raise ValueError(f"row_steps: ascending row indices below {n * m} are needed")
        ds = np.take(window_jy(jac_t, dy, nb, False), index)
        ds *= sign
        ds += rp
        dl = lam * ds
        dl += rc
        dl /= s
        np.negative(dl, out=dl)
        return ds, dl
    dy = np.ascontiguousarray(dy, dtype=np.float64)
    if dy.ndim != 1 or nb < 1 or (n and (n - 1) * nb + width > len(dy)):
        raise ValueError(f"row_steps: {n} windows of {width} every {nb} do not fit in a "
                         f"vector of shape {dy.shape}")
    ds, dl, scratch = np.empty(k), np.empty(k), np.empty(max(m, 1))
    if lib.optgait_row_steps(n, nb, width, m, _ptr(jac_t), _ptr(dy), k,
                             _ptr(index), _ptr(sign), _ptr(rp),
                             _ptr(lam), _ptr(s), _ptr(rc),
                             _ptr(scratch), _ptr(ds), _ptr(dl)):
        raise ValueError(f"row_steps: ascending row indices below {n * m} are needed")
    return ds, dl


def augmented_assemble(band: Array, copy: Array | None, n_nodes: int, nb: int, block: int,
                       upper: Array, upper_pairs: NDArray[np.int64], stiff: Array,
                       stiff_pairs: NDArray[np.int64], diag_entries: NDArray[np.int64],
                       stiff_diagonal: Array, diagonal: Array) -> tuple[Array, float]:
    """The interior point's scaled augmented Newton matrix into ``band``, compiled.

    In one call, and equal to the bit to these passes (the compiled :func:`add_windows` and
    :func:`scale_symmetric`, NumPy for the rest): ``band`` (size, k + 1) zeroed; node j's
    ``upper[j]`` and ``stiff[j]`` added at their pairs (``block`` apart); the auxiliaries'
    diagonal -1 (1 past the last node) and ``diagonal`` (n_blocks nb) added at the
    variables; the scale ``1 / sqrt(max(|k_diag|, 1e-300))`` at the variables (1 at the
    auxiliaries), ``k_diag`` the windows' sum of ``upper[:, diag_entries] + stiff_diagonal``
    plus ``diagonal``; ``band`` scaled on both sides and, with ``copy``, copied there.
    Returns the scale and the largest ``|entry|`` of the scaled band (NaN where one is).

    Raises:
        ValueError: An argument's shape or a pair does not fit (nothing written).
        RuntimeError: The kernels are not compiled.

    """
    lib = _load()
    if lib is None:
        raise RuntimeError("augmented_assemble: the kernels are not compiled")
    size, k = _band_arg(band, "augmented_assemble: band")
    n_blocks = size // block if block > 0 else 0
    width = len(diag_entries)
    upper = np.ascontiguousarray(upper, dtype=np.float64)
    stiff = np.ascontiguousarray(stiff, dtype=np.float64)
    stiff_diagonal = np.ascontiguousarray(stiff_diagonal, dtype=np.float64)
    upper_pairs, stiff_pairs, diag_entries = (np.ascontiguousarray(v, dtype=np.int64) for v in
                                              (upper_pairs, stiff_pairs, diag_entries))
    diagonal = _vector_arg(diagonal, n_blocks * nb, "augmented_assemble: diagonal")
    fits = (block > nb >= 1 and n_blocks * block == size and n_nodes <= n_blocks
            and upper.ndim == stiff.ndim == 2 and len(upper) >= n_nodes
            and len(stiff) >= n_nodes and stiff_diagonal.shape == (n_nodes, width)
            and width and (n_nodes - 1) * nb + width <= n_blocks * nb
            and diag_entries.min() >= 0 and diag_entries.max() < upper.shape[1])
    for pairs, values in ((upper_pairs, upper), (stiff_pairs, stiff)):
        fits = fits and pairs.ndim == 2 and pairs.shape[1] == 3 and (
            not len(pairs) or not n_nodes or (
                pairs.min() >= 0 and pairs[:, 1].max() <= k
                and pairs[:, 2].max() < values.shape[1]
                and (pairs[:, 0] + pairs[:, 1]).max() + (n_nodes - 1) * block < size))
    if copy is not None and (copy.shape != band.shape or copy.dtype != np.float64
                             or not copy.flags.c_contiguous or not copy.flags.writeable):
        fits = False
    if not fits:
        raise ValueError("augmented_assemble: the band, the pairs or the values do not fit")
    k_diag, scale = np.empty(n_blocks * nb), np.empty(size)
    largest = lib.optgait_augmented_assemble(
        n_nodes, nb, width, block, n_blocks, k, len(upper_pairs), _ptr(upper_pairs),
        upper.shape[1], _ptr(upper), len(stiff_pairs), _ptr(stiff_pairs),
        stiff.shape[1], _ptr(stiff), _ptr(diag_entries),
        _ptr(stiff_diagonal), _ptr(diagonal), _ptr(k_diag),
        _ptr(scale), _ptr(band), None if copy is None else _ptr(copy))
    return scale, float(largest)


def block_spread(rhs: Array, scale: Array, nb: int, block: int,
                 keep: bool = False) -> tuple[Array, Array | None]:
    """Right-hand sides of the variables (n_blocks nb, r) as scaled augmented columns.

    Returns ``work`` (r, n_blocks block) with ``work[c, b block + q] = rhs[b nb + q, c]
    scale[b block + q]`` (zero at the ``block - nb`` auxiliaries of every block), and with
    ``keep`` a copy of it. Compiled; the same products as the NumPy passes.
    """
    lib = _load()
    if lib is None:
        raise RuntimeError("block_spread: the kernels are not compiled")
    rhs = np.ascontiguousarray(rhs, dtype=np.float64)
    r = 1 if rhs.ndim == 1 else rhs.shape[1]
    n_blocks = len(rhs) // nb if nb > 0 else 0
    if rhs.ndim > 2 or not 0 < nb <= block or n_blocks * nb != len(rhs):
        raise ValueError(f"block_spread: right-hand sides ({n_blocks} {nb}, r) are needed, "
                         f"not {rhs.shape}")
    scale = _vector_arg(scale, n_blocks * block, "block_spread: scale")
    work = np.empty((r, n_blocks * block))
    copy = np.empty_like(work) if keep else None
    lib.optgait_block_spread(n_blocks, nb, block, r, _ptr(rhs), _ptr(scale),
                             _ptr(work), None if copy is None else _ptr(copy))
    return work, copy


def block_gather(x: Array, scale: Array, nb: int, block: int) -> Array:
    """The variables' entries of scaled augmented columns ``x`` (r, n_blocks block), unscaled.

    ``out[b nb + q, c] = x[c, b block + q] scale[b block + q]`` (n_blocks nb, r); compiled.
    """
    lib = _load()
    if lib is None:
        raise RuntimeError("block_gather: the kernels are not compiled")
    x = np.ascontiguousarray(x, dtype=np.float64)
    if x.ndim != 2 or not 0 < nb <= block or x.shape[1] % block:
        raise ValueError(f"block_gather: columns (r, n_blocks {block}) are needed, not "
                         f"{x.shape}")
    n_blocks = x.shape[1] // block
    scale = _vector_arg(scale, n_blocks * block, "block_gather: scale")
    out = np.empty((n_blocks * nb, x.shape[0]))
    lib.optgait_block_gather(n_blocks, nb, block, x.shape[0], _ptr(x),
                             _ptr(scale), _ptr(out))
    return out


@dataclass(frozen=True)
class RowResiduals:
    """The active rows' residuals at an iterate (:func:`row_residuals`)."""

    c: Array
    """``sign (r - bound)``."""
    rp: Array
    """``c - s``."""
    comp: Array
    """``s lam``."""
    bound_viol: float
    """``max(-c)``, at least 0."""
    comp_sum: float
    """``sum(comp)``."""
    lam_max: float
    """``max(lam)``, at least 0."""
    rp_abs_sum: float
    """``sum |rp|``."""
    rp_abs_max: float
    """``max |rp|``, at least 0."""
    lam_sum: float
    """``sum(lam)``."""
    comp_max: float
    """``max(comp)``, at least 0."""


def row_residuals(r: Array, index: NDArray[np.int64], sign: Array, bound: Array, s: Array,
                  lam: Array, compiled: bool = True) -> RowResiduals:
    """The residuals of the active rows ``index`` of the node rows ``r`` (flattened).

    Compiled in one pass, equal to the bit to the NumPy passes that serve without a compiler
    (sums as ``np.sum`` adds, pairwise; maxima as ``np.max(..., initial=0.0)``, NaN where an
    entry is NaN).
    """
    k = len(index)
    sign, bound, s, lam = (_vector_arg(v, k, f"row_residuals: {name}") for v, name in
                           ((sign, "sign"), (bound, "bound"), (s, "s"), (lam, "lam")))
    r = np.ascontiguousarray(r, dtype=np.float64)
    index = np.ascontiguousarray(index, dtype=np.int64)
    lib = _load() if compiled else None
    if lib is None:
        c = sign * (np.take(r, index) - bound)
        rp = c - s
        comp = s * lam
        abs_rp = np.abs(rp)
        return RowResiduals(c, rp, comp, float(np.max(-c, initial=0.0)), float(comp.sum()),
                            float(np.max(lam, initial=0.0)), float(abs_rp.sum()),
                            float(np.max(abs_rp, initial=0.0)), float(lam.sum()),
                            float(np.max(comp, initial=0.0)))
    if index.ndim != 1 or (k and (index.min() < 0 or index.max() >= r.size)):
        raise ValueError(f"row_residuals: row indices below {r.size} are needed")
    c, rp, comp, scratch, out = (np.empty(k), np.empty(k), np.empty(k), np.empty(k),
                                 np.empty(7))
    lib.optgait_row_residuals(k, _ptr(index), _ptr(r), _ptr(sign),
                              _ptr(bound), _ptr(s), _ptr(lam), _ptr(c),
                              _ptr(rp), _ptr(comp), _ptr(scratch),
                              _ptr(out))
    return RowResiduals(c, rp, comp, *(float(v) for v in out))


def accept_rows(s: Array, ds: Array, lam: Array, dl: Array, alpha: float, a_d: float,
                mu: float, kappa: float, compiled: bool = True) -> tuple[Array, Array]:
    """The next slacks and row multipliers after a step (the interior point's ``_accept``).

    ``s+ = max(s + alpha ds, 1e-20)``; ``lam+ = lam + a_d dl``, for ``mu > 0`` clipped to
    ``[mu / (kappa s+), kappa mu / s+]`` (eq. 16), then at least 1e-20. Compiled in one
    pass, equal to the bit to the NumPy passes (NaN where NumPy's maximum and clip give it).
    """
    k = len(s)
    s, ds, lam, dl = (_vector_arg(v, k, f"accept_rows: {name}") for v, name in
                      ((s, "s"), (ds, "ds"), (lam, "lam"), (dl, "dl")))
    lib = _load() if compiled else None
    if lib is None:
        s_next = np.maximum(s + alpha * ds, 1e-20)
        lam_next = lam + a_d * dl
        if mu > 0.0:
            lam_next = np.clip(lam_next, mu / (kappa * s_next), kappa * mu / s_next)
        return s_next, np.maximum(lam_next, 1e-20)
    s_next, lam_next = np.empty(k), np.empty(k)
    lib.optgait_accept_rows(k, _ptr(s), _ptr(ds), _ptr(lam), _ptr(dl),
                            alpha, a_d, mu, kappa, _ptr(s_next), _ptr(lam_next))
    return s_next, lam_next


def min_ratio(step: Array, value: Array, compiled: bool = True) -> float:
    """``np.min(step / value, initial=0.0)`` (NaN where a quotient is), compiled in one pass."""
    k = len(value)
    step, value = _vector_arg(step, k, "min_ratio: step"), _vector_arg(value, k, "min_ratio")
    lib = _load() if compiled else None
    if lib is None:
        return float(np.min(step / value, initial=0.0))
    return float(lib.optgait_min_ratio(k, _ptr(step), _ptr(value)))


def affine_complementarity(s: Array, ds: Array, lam: Array, dl: Array, a_p: float,
                           a_d: float, compiled: bool = True) -> float:
    """``np.sum((s + a_p ds) (lam + a_d dl))``, compiled in one pass (the same roundings)."""
    k = len(s)
    s, ds, lam, dl = (_vector_arg(v, k, f"affine_complementarity: {name}") for v, name in
                      ((s, "s"), (ds, "ds"), (lam, "lam"), (dl, "dl")))
    lib = _load() if compiled else None
    if lib is None:
        return float(((s + a_p * ds) * (lam + a_d * dl)).sum())
    scratch = np.empty(k)
    return float(lib.optgait_affine_complementarity(k, _ptr(s), _ptr(ds),
                                                    _ptr(lam), _ptr(dl), a_p, a_d,
                                                    _ptr(scratch)))


def quotient_sum(step: Array, value: Array, compiled: bool = True) -> float:
    """``np.sum(step / value)``, compiled in one pass (the same roundings)."""
    k = len(value)
    step = _vector_arg(step, k, "quotient_sum: step")
    value = _vector_arg(value, k, "quotient_sum: value")
    lib = _load() if compiled else None
    if lib is None:
        return float(np.sum(step / value))
    scratch = np.empty(k)
    return float(lib.optgait_quotient_sum(k, _ptr(step), _ptr(value),
                                          _ptr(scratch)))


def place(values: Array, index: NDArray[np.int64], out: Array, sign: Array | None = None,
          compiled: bool = True) -> Array:
    """``out.flat[index] = values`` (times ``sign`` where given), in place; ``out``.

    Compiled: one loop instead of NumPy's fancy-index assignment (which took 46 us for the
    20,822 rows of the seed 002 walk at 10 ms); the same values.
    """
    k = len(index)
    values = _vector_arg(values, k, "place: values")
    if sign is not None:
        sign = _vector_arg(sign, k, "place: sign")
    if out.dtype != np.float64 or not out.flags.c_contiguous or not out.flags.writeable:
        raise ValueError("place: a writeable C-contiguous float64 array is needed")
    lib = _load() if compiled else None
    if lib is None:
        out.ravel()[index] = values if sign is None else sign * values
        return out
    index = np.ascontiguousarray(index, dtype=np.int64)
    if lib.optgait_place(k, _ptr(index), _ptr(values),
                         None if sign is None else _ptr(sign), out.size, _ptr(out)):
        raise ValueError(f"place: row indices below {out.size} are needed")
    return out


def rhs_weights(index: NDArray[np.int64], sign: Array, lam: Array, rp: Array, rc: Array,
                s: Array, out: Array, compiled: bool = True) -> Array:
    """``out.flat[index] = sign (lam rp + rc) / s``, in place; ``out``.

    The Newton right-hand side's row weights in the (n, m) layout, in one compiled pass;
    the same values as the NumPy passes.
    """
    k = len(index)
    sign, lam, rp, rc, s = (_vector_arg(v, k, f"rhs_weights: {name}") for v, name in
                            ((sign, "sign"), (lam, "lam"), (rp, "rp"), (rc, "rc"), (s, "s")))
    if out.dtype != np.float64 or not out.flags.c_contiguous or not out.flags.writeable:
        raise ValueError("rhs_weights: a writeable C-contiguous float64 array is needed")
    lib = _load() if compiled else None
    if lib is None:
        weights = lam * rp
        weights += rc
        weights /= s
        out.ravel()[index] = sign * weights
        return out
    index = np.ascontiguousarray(index, dtype=np.int64)
    if lib.optgait_rhs_weights(k, _ptr(index), _ptr(sign), _ptr(lam), _ptr(rp), _ptr(rc),
                               _ptr(s), out.size, _ptr(out)):
        raise ValueError(f"rhs_weights: row indices below {out.size} are needed")
    return out


def scatter_rhs(local: Array, nb: int, rd: Array, fixed: NDArray[np.int64],
                compiled: bool = True) -> Array:
    """``-(scatter(local) + rd)``, 0 at ``fixed``: the Newton right-hand side from the windows.

    ``local`` (n, width) are the windows' vectors, summed into the variable vector (the
    length of ``rd``) as :meth:`optgait.nlp.interior_point.WindowStructure.scatter` sums
    them; compiled in one call, the same values.
    """
    local = np.ascontiguousarray(local, dtype=np.float64)
    rd = np.ascontiguousarray(rd, dtype=np.float64)
    fixed = np.ascontiguousarray(fixed, dtype=np.int64)
    if local.ndim != 2 or rd.ndim != 1 or nb < 1:
        raise ValueError(f"scatter_rhs: windows (n, width) and a vector are needed, not "
                         f"{local.shape} and {rd.shape}")
    n, width = local.shape
    n_vars = len(rd)
    if (n and (n - 1) * nb + width > n_vars) or (
            len(fixed) and (fixed.min() < 0 or fixed.max() >= n_vars)):
        raise ValueError(f"scatter_rhs: {n} windows of {width} every {nb} or the held "
                         f"variables do not fit in {n_vars}")
    lib = _load() if compiled else None
    if lib is None:
        out = window_scatter(local, nb, n_vars, compiled=False)
        out += rd
        np.negative(out, out=out)
        out[fixed] = 0.0
        return out
    out = np.empty(n_vars)
    lib.optgait_scatter_rhs(n, nb, width, _ptr(local), n_vars, _ptr(rd), len(fixed),
                            _ptr(fixed), _ptr(out))
    return out


def window_scatter(local: Array, nb: int, n_vars: int, compiled: bool = True) -> Array:
    """The windows' vectors ``local`` (n, width) summed into a vector of ``n_vars`` entries.

    As :meth:`optgait.nlp.interior_point.WindowStructure.scatter` sums them (the NumPy form
    here), compiled in one call; the same values.
    """
    local = np.ascontiguousarray(local, dtype=np.float64)
    if local.ndim != 2 or nb < 1 or (len(local) and (len(local) - 1) * nb
                                     + local.shape[1] > n_vars):
        raise ValueError(f"window_scatter: windows (n, width) every {nb} that fit in "
                         f"{n_vars} are needed, not {local.shape}")
    n, width = local.shape
    lib = _load() if compiled else None
    out = np.zeros(n_vars)
    if lib is None:
        span = nb * n
        for a in range(width):
            out[a:a + span:nb] += local[:, a]
        return out
    lib.optgait_window_scatter(n, nb, width, _ptr(local), n_vars, _ptr(out))
    return out
