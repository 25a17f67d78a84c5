"""The few LAPACK routines of optgait's default path, from NumPy's own LAPACK, without SciPy.

Importing any part of SciPy is a large share of a process's start-up (``scipy._lib`` touches
every lazy NumPy submodule; benchmarks/README.md, ``end_to_end.py``), and ``optgait
solve``'s path needs three of its LAPACK routines:

- :func:`solve_banded`: ``scipy.linalg.solve_banded``, LAPACK's ``dgbsv`` (the B-spline fit
  of the guess, the clamped height spline, the LIP warm start's recursions);
- :class:`Cholesky`: ``dpotrf`` / ``dpotrs`` of a small dense matrix (the whole-body IK's
  damped Newton steps).

NumPy's wheels carry OpenBLAS with its LAPACK (``scipy-openblas``, the library SciPy's
wheels carry too), loaded with NumPy; this module calls those routines there by ctypes, so
the results are SciPy's to the bit where both libraries are the same OpenBLAS (the tests
compare): the interior point's iterates and the correction loop move with any rounding.
Where NumPy has no such library (another build of NumPy), SciPy serves, imported then.
"""

from __future__ import annotations

import ctypes
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

_lock = threading.Lock()
_tried = False


@dataclass(frozen=True)
class _Lapack:
    """NumPy's LAPACK: three routines and its integer type."""

    int_type: Any
    """``ctypes.c_int64`` (OpenBLAS built with 64-bit integers) or ``c_int32``."""
    int_dtype: Any
    one: Any
    """The integer 1 (read only by the routines)."""
    dgbsv: Any
    dpotrf: Any
    dpotrs: Any


_lapack: _Lapack | None = None


def _find() -> _Lapack | None:
    """NumPy's bundled OpenBLAS, if NumPy was built with it and it has these routines."""
    try:
        config = np.__config__.CONFIG["Build Dependencies"]["lapack"]
    except (AttributeError, KeyError, TypeError):
        return None
    if config.get("name") != "scipy-openblas":
        return None
    wide = "USE64BITINT" in str(config.get("openblas configuration", ""))
    suffix = "_64_" if wide else "_"
    root = Path(np.__file__).resolve().parent
    for path in sorted([*root.parent.glob("numpy.libs/libscipy_openblas*"),
                        *root.glob(".dylibs/libscipy_openblas*")]):
        try:
            lib = ctypes.CDLL(str(path))  # loaded already by NumPy: the same library
            routines = [getattr(lib, f"scipy_{name}{suffix}")
                        for name in ("dgbsv", "dpotrf", "dpotrs")]
        except (OSError, AttributeError):
            continue
        integer = ctypes.c_int64 if wide else ctypes.c_int32
        ref, pointer, text = ctypes.POINTER(integer), ctypes.c_void_p, ctypes.c_char_p
        signatures = ([ref, ref, ref, ref, pointer, ref, pointer, pointer, ref, ref],  # dgbsv
                      [text, ref, pointer, ref, ref, ctypes.c_size_t],  # dpotrf (uplo's length)
                      [text, ref, ref, pointer, ref, pointer, ref, ref, ctypes.c_size_t])
        for routine, args in zip(routines, signatures, strict=True):
            routine.restype, routine.argtypes = None, args
        return _Lapack(integer, np.int64 if wide else np.int32, integer(1), *routines)
    return None


def _load() -> _Lapack | None:
    global _lapack, _tried
    if _tried:  # (no lock once found: the IK asks for every step)
        return _lapack
    with _lock:
        if not _tried:
            _lapack = _find()
            _tried = True  # (after: another thread reads _lapack once it sees this)
        return _lapack


def available() -> bool:
    """Whether NumPy's LAPACK serves (else SciPy's)."""
    return _load() is not None


def address(array: Any) -> int:
    """The address of a C-contiguous NumPy array's data (``array.ctypes.data``, faster).

    By ctypes' buffer interface where the array is writable (a third of the time of
    NumPy's ``ctypes`` attribute, which the compiled kernels' calls read about 90 times an
    interior-point iteration), else by that attribute.
    """
    try:
        return ctypes.addressof(ctypes.c_char.from_buffer(array))
    except (TypeError, ValueError, BufferError):
        return int(array.ctypes.data)



def solve_banded(lower: int, upper: int, band: Array, rhs: Array,
                 numpy_lapack: bool = True) -> Array:
    """``x`` with ``A x = rhs``, ``A`` given by its diagonals: ``scipy.linalg.solve_banded``.

    Args:
        lower: Sub-diagonals of ``A`` (n x n).
        upper: Super-diagonals of ``A``; not both 1 (SciPy solves tridiagonal systems by
            another routine, ``gtsv``).
        band: (lower + upper + 1, n): ``band[upper + i - j, j] = A[i, j]``.
        rhs: (n,) or (n, r).
        numpy_lapack: False: SciPy's ``solve_banded`` (as where NumPy has no LAPACK).

    Raises:
        np.linalg.LinAlgError: ``A`` is singular (a zero pivot).

    """
    band = np.asarray(band, dtype=np.float64)
    rhs = np.asarray(rhs, dtype=np.float64)
    n = band.shape[1] if band.ndim == 2 else -1
    if (lower < 0 or upper < 0 or (lower, upper) == (1, 1)
            or band.shape != (lower + upper + 1, n) or rhs.ndim not in (1, 2)
            or rhs.shape[0] != n):
        raise ValueError(f"solve_banded: a band ({lower + upper + 1}, n) (not tridiagonal) "
                         f"and a right-hand side (n,) or (n, r) are needed, not "
                         f"{band.shape} and {rhs.shape}")
    lapack = _load() if numpy_lapack else None
    if lapack is None:
        from scipy.linalg import solve_banded as scipy_solve_banded

        return np.asarray(scipy_solve_banded((lower, upper), band, rhs, check_finite=False))
    ab = np.zeros((n, 2 * lower + upper + 1))  # LAPACK's storage by columns, fill-in first
    ab[:, lower:] = band.T
    x = np.array(rhs.reshape(n, -1).T, order="C")  # by columns: one right-hand side a row
    pivots = np.empty(n, dtype=lapack.int_dtype)
    integer, info = lapack.int_type, lapack.int_type(0)
    size = integer(n)
    lapack.dgbsv(size, integer(lower), integer(upper), integer(x.shape[0]), address(ab),
                 integer(ab.shape[1]), address(pivots), address(x), size, info)
    if info.value != 0:
        raise np.linalg.LinAlgError(f"singular matrix (dgbsv info {info.value})")
    return x.T.reshape(rhs.shape)


class Cholesky:
    """``A = U^T U`` of a small symmetric positive definite matrix, and solves with it.

    LAPACK's ``dpotrf`` and ``dpotrs``, called directly: NumPy's ``linalg`` has no
    triangular solve, and its ``solve``'s overhead dominates at 20 x 20.

    Args:
        matrix: (n, n), symmetric (LAPACK reads its upper triangle); not modified.
        numpy_lapack: False: SciPy's LAPACK (as where NumPy has none).

    """

    def __init__(self, matrix: Array, numpy_lapack: bool = True) -> None:
        self._lapack = _load() if numpy_lapack else None
        matrix = np.asarray(matrix, dtype=np.float64)
        self.n = matrix.shape[0]
        if self._lapack is None:
            from scipy.linalg.lapack import dpotrf

            self.factor, info = dpotrf(matrix, lower=0, clean=0, overwrite_a=0)
            self.ok = bool(info == 0)
            return
        info = self._lapack.int_type(0)
        self.factor = np.array(matrix.T, order="C")  # A by columns, as LAPACK reads it
        self._size = size = self._lapack.int_type(self.n)
        self._lapack.dpotrf(b"U", size, address(self.factor), size, info, 1)
        self.ok = info.value == 0
        """Whether ``A`` is positive definite to working precision (else no solve)."""

    def solve(self, rhs: Array) -> Array:
        """``A^-1 rhs`` for ``rhs`` (n,); a new array."""
        if not self.ok:
            raise np.linalg.LinAlgError("the matrix is not positive definite")
        if self._lapack is None:
            from scipy.linalg.lapack import dpotrs

            x, info = dpotrs(self.factor, rhs, lower=0)
        else:
            x = np.array(rhs, dtype=np.float64)
            if x.shape != (self.n,):
                raise ValueError(f"Cholesky.solve: a right-hand side ({self.n},) is needed, "
                                 f"not {x.shape}")
            status, size = self._lapack.int_type(0), self._size
            self._lapack.dpotrs(b"U", size, self._lapack.one, address(self.factor), size,
                                address(x), size, status, 1)
            info = status.value
        if info != 0:
            raise np.linalg.LinAlgError(f"dpotrs info {info}")
        return np.asarray(x)
