"""optgait.linalg (NumPy's LAPACK) against SciPy and dense NumPy, and the SciPy-free start-up."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.linalg.lapack as lapack

from optgait import linalg
from optgait.nlp import compiled

ROOT = Path(__file__).resolve().parent.parent

needs_numpy_lapack = pytest.mark.skipif(not linalg.available(),
                                        reason="NumPy carries no LAPACK of its own here")


def _dense(lower: int, upper: int, band: np.ndarray) -> np.ndarray:
    n = band.shape[1]
    a = np.zeros((n, n))
    for j in range(n):
        for i in range(max(0, j - upper), min(n, j + lower + 1)):
            a[i, j] = band[upper + i - j, j]
    return a


def _bands(seed: int, count: int) -> list[tuple[int, int, np.ndarray, np.ndarray]]:
    """Random well-conditioned band systems (a dominant diagonal), including optgait's own
    shapes: (3, 2), the B-spline fit's, and (1, 0), the LIP recursion's."""
    rng = np.random.default_rng(seed)
    out = []
    for c in range(count):
        lower, upper = ((3, 2), (1, 0), (0, 3), (4, 4), (2, 0))[c % 5]
        n = int(rng.integers(1, 60))
        band = rng.standard_normal((lower + upper + 1, n))
        band[upper] += 3.0 * np.sign(band[upper]) * (lower + upper)
        rhs = rng.standard_normal((n, 2) if c % 2 else n)
        out.append((lower, upper, band, rhs))
    return out


@needs_numpy_lapack
def test_solve_banded_is_scipys_to_the_bit() -> None:
    """The same dgbsv as SciPy's (both wheels' OpenBLAS): the guess, the heights and the
    warm start, and so every iterate after them, stay SciPy's; also with row interchanges
    (random bands pivot)."""
    for lower, upper, band, rhs in _bands(0, 200):
        ours = linalg.solve_banded(lower, upper, band, rhs)
        reference = sla.solve_banded((lower, upper), band, rhs, check_finite=False)
        assert ours.shape == reference.shape
        assert np.array_equal(ours, reference)


@pytest.mark.parametrize("numpy_lapack", [True, False])
def test_solve_banded_solves_the_dense_system(numpy_lapack: bool) -> None:
    """Against NumPy's dense solve: the condition numbers stay below 1e3, so 1e-12."""
    for lower, upper, band, rhs in _bands(1, 50):
        x = linalg.solve_banded(lower, upper, band, rhs, numpy_lapack=numpy_lapack)
        np.testing.assert_allclose(x, np.linalg.solve(_dense(lower, upper, band), rhs),
                                   rtol=1e-12, atol=1e-12)


def test_solve_banded_refuses_singular_systems_and_bad_shapes() -> None:
    band = np.ones((2, 4))
    band[0, 2] = 0.0  # a zero diagonal entry of a lower bidiagonal matrix: singular
    with pytest.raises(np.linalg.LinAlgError, match="singular"):
        linalg.solve_banded(1, 0, band, np.ones(4))
    with pytest.raises(ValueError, match=r"band \(3, n\)"):
        linalg.solve_banded(1, 1, np.ones((3, 4)), np.ones(4))  # tridiagonal: SciPy's gtsv
    with pytest.raises(ValueError, match="right-hand side"):
        linalg.solve_banded(1, 0, np.ones((2, 4)), np.ones(5))


def _normal_matrices(seed: int, count: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """Damped normal matrices J^T J + lambda^2 I like the IK's (columns scaled over six
    decades, damping 1e-12 .. 1e-2)."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        n = int(rng.integers(1, 33))
        jac = rng.standard_normal((int(rng.integers(n, 40)), n)) * 10.0 ** rng.uniform(-3, 3, n)
        normal = jac.T @ jac
        normal.flat[:: n + 1] += 10.0 ** rng.uniform(-12, -2)
        out.append((normal, rng.standard_normal(n)))
    return out


@needs_numpy_lapack
def test_cholesky_is_scipys_lapack_to_the_bit() -> None:
    """The IK's damped steps as SciPy's dpotrf / dpotrs made them: the whole-body results,
    and through the correction loop every re-solve, stay the same."""
    for normal, rhs in _normal_matrices(0, 300):
        factor, info = lapack.dpotrf(normal, lower=0, clean=0, overwrite_a=0)
        ours = linalg.Cholesky(normal)
        assert ours.ok == (info == 0)
        if ours.ok:
            assert np.array_equal(ours.solve(rhs), lapack.dpotrs(factor, rhs, lower=0)[0])


@pytest.mark.parametrize("numpy_lapack", [True, False])
def test_cholesky_solves_and_refuses_indefinite_matrices(numpy_lapack: bool) -> None:
    """Against NumPy's dense solve on well-conditioned matrices (1e-10), and an indefinite
    matrix is reported, not solved."""
    rng = np.random.default_rng(2)
    for n in (1, 5, 20):
        jac = rng.standard_normal((n + 3, n))
        normal = jac.T @ jac + 0.1 * np.eye(n)
        rhs = rng.standard_normal(n)
        before = normal.copy()
        chol = linalg.Cholesky(normal, numpy_lapack=numpy_lapack)
        assert chol.ok
        np.testing.assert_allclose(chol.solve(rhs), np.linalg.solve(normal, rhs), rtol=1e-10)
        assert np.array_equal(normal, before)  # not modified
    indefinite = linalg.Cholesky(np.diag([1.0, -1.0, 2.0]), numpy_lapack=numpy_lapack)
    assert not indefinite.ok
    with pytest.raises(np.linalg.LinAlgError, match="not positive definite"):
        indefinite.solve(np.ones(3))


@needs_numpy_lapack
@pytest.mark.skipif(compiled.compiler() is None,
                    reason="no C compiler: the interior point's LAPACK fallbacks need SciPy")
def test_optgait_solve_imports_no_scipy(tmp_path: Path) -> None:
    """``optgait solve`` on the seed 002 walk (auto: banded, whole-body verification with
    Pinocchio, the correction loop) in a fresh interpreter loads no SciPy module: importing
    any costs the command about 0.3 s of start-up (issue 14); nor NumPy's lazily imported
    ``ma``, ``random``, ``f2py`` and ``testing`` (10-100 ms each: ``np.unique`` imports
    ``numpy.ma``)."""
    script = (
        "import sys\n"
        "from optgait.cli import main\n"
        f"code = main(['solve', {str(ROOT / 'problems' / 'seed002_biped14_walk.toml')!r}, "
        f"'--set', 'discretisation.dt=0.05', '--no-figures', '--out', "
        f"{str(tmp_path / 'out')!r}])\n"
        "print('exit', code)\n"
        "lazy = ('ma', 'random', 'f2py', 'testing')\n"
        "print('numpy', sorted(m for m in sys.modules if m.split('.')[:2] in\n"
        "                      [['numpy', name] for name in lazy]))\n"
        "print('scipy', sorted(m for m in sys.modules if m.split('.')[0] == 'scipy'))\n")
    path = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH", "")) if p)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=120, check=False, cwd=tmp_path,
                          env={**os.environ, "PYTHONPATH": path})
    assert proc.returncode == 0, proc.stderr
    assert "verified" in proc.stdout and "exit 0" in proc.stdout, proc.stdout
    assert proc.stdout.strip().splitlines()[-2:] == ["numpy []", "scipy []"], proc.stdout
