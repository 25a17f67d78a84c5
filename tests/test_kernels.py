"""The compiled banded LDL^T and its band kernels against dense NumPy references."""

import warnings
from pathlib import Path

import numpy as np
import pytest

from optgait.nlp import interior_point as ip
from optgait.nlp import kernels


@pytest.fixture(autouse=True)
def _cache(tmp_path_factory: pytest.TempPathFactory, monkeypatch: pytest.MonkeyPatch) -> None:
    """The library goes to a session directory, not the user's cache."""
    monkeypatch.setenv("OPTGAIT_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "cache"))


def _lower_band(M: np.ndarray, k: int) -> np.ndarray:
    """``band[j, d] = M[j + d, j]`` (zero past the last row)."""
    n = len(M)
    band = np.zeros((n, k + 1))
    for d in range(k + 1):
        band[:n - d, d] = np.diagonal(M, -d)
    return band


def _quasi_definite(n_pos: int, n_neg: int, k: int, seed: int) -> np.ndarray:
    """A symmetric band matrix ``[[H, B^T], [B, -C]]`` (H, C positive definite), its rows
    interleaved so that the band is k wide."""
    rng = np.random.default_rng(seed)
    n = n_pos + n_neg
    order = rng.permutation(n)  # which slots are "positive" unknowns
    positive = np.zeros(n, dtype=bool)
    positive[order[:n_pos]] = True
    M = np.zeros((n, n))
    for i in range(n):
        for j in range(max(0, i - k), i):
            M[i, j] = M[j, i] = rng.standard_normal() if positive[i] != positive[j] else (
                0.1 * rng.standard_normal() * (1.0 if positive[i] else -1.0))
    # Diagonal dominance within each sign keeps H and C definite.
    for i in range(n):
        same = np.abs(M[i, (positive == positive[i])]).sum()
        M[i, i] = (1.0 + same) * (1.0 if positive[i] else -1.0)
    return M


@pytest.mark.parametrize(("n_pos", "n_neg", "k"), [(1, 0, 0), (30, 10, 3), (40, 40, 7),
                                                   (25, 50, 13)])
def test_solves_like_a_dense_solve_and_counts_the_inertia(n_pos: int, n_neg: int,
                                                          k: int) -> None:
    assert kernels.available()
    M = _quasi_definite(n_pos, n_neg, k, seed=n_pos + k)
    factor = kernels.BandLdl(_lower_band(M, k))
    rng = np.random.default_rng(7)
    for shape in ((len(M),), (len(M), 3)):
        rhs = rng.standard_normal(shape)
        x = factor.solve(rhs)
        assert x.shape == rhs.shape
        np.testing.assert_allclose(x, np.linalg.solve(M, rhs), rtol=1e-10, atol=1e-12)
    assert factor.negative == int(np.sum(np.linalg.eigvalsh(M) < 0)) == n_neg


def test_a_zero_pivot_is_reported() -> None:
    """``[[0, 1], [1, 0]]`` has no LDL^T without pivoting; a NaN entry neither."""
    with pytest.raises(np.linalg.LinAlgError, match="pivot 0"):
        kernels.BandLdl(np.array([[0.0, 1.0], [0.0, 0.0]]))
    with pytest.raises(np.linalg.LinAlgError, match="pivot 1"):
        kernels.BandLdl(np.array([[1.0, 1.0], [np.nan, 0.0]]))
    with pytest.raises(ValueError, match="C-contiguous"):
        kernels.BandLdl(np.zeros((3, 2)).T)


@pytest.mark.parametrize("compiled", [True, False], ids=["compiled", "numpy"])
def test_band_kernels_match_dense_sums(compiled: bool) -> None:
    """Per-node values added at (column + node step, distance), then scaled symmetrically,
    equal the dense matrix built entry by entry."""
    assert kernels.available() or not compiled
    rng = np.random.default_rng(5)
    n_nodes, step, k = 9, 3, 5
    n = n_nodes * step + k
    pairs = np.array([(0, 0, 0), (0, 2, 1), (1, 4, 2), (2, 1, 3), (0, 2, 4)], dtype=np.int64)
    values = rng.standard_normal((n_nodes, 5))
    scale = rng.uniform(0.5, 2.0, n)
    band = np.zeros((n, k + 1))
    kernels.add_windows(band, pairs, values, step, compiled)
    kernels.scale_symmetric(band, scale, compiled)
    dense = np.zeros((n, n))
    for j in range(n_nodes):
        for col, d, entry in pairs.tolist():
            dense[col + j * step + d, col + j * step] += values[j, entry]
    dense = scale[:, None] * dense * scale[None, :]
    np.testing.assert_allclose(band, _lower_band(dense, k), rtol=1e-14, atol=0.0)


@pytest.mark.parametrize("compiled", [True, False], ids=["compiled", "numpy"])
def test_window_product_matches_the_dense_jacobian(compiled: bool) -> None:
    """``J y`` from the nodes' window Jacobians equals the product with the dense
    (N m, n_vars) Jacobian built entry by entry (windows of 7 every 2: overlapping)."""
    assert kernels.available() or not compiled
    rng = np.random.default_rng(6)
    n, nb, width, m = 11, 2, 7, 5
    n_vars = (n - 1) * nb + width
    jac_t, y = rng.standard_normal((n, width, m)), rng.standard_normal(n_vars)
    dense = np.zeros((n * m, n_vars))
    for j in range(n):
        dense[j * m:(j + 1) * m, j * nb:j * nb + width] = jac_t[j].T
    np.testing.assert_allclose(kernels.window_jy(jac_t, y, nb, compiled),
                               (dense @ y).reshape(n, m), rtol=1e-13, atol=1e-13)
    with pytest.raises(ValueError, match="do not fit"):
        kernels.window_jy(jac_t, y[:-1], nb, compiled)
    with pytest.raises(ValueError, match="C-contiguous"):
        kernels.window_jy(jac_t.transpose(0, 2, 1), y, nb, compiled)


def test_a_matrix_without_ldl_falls_back_to_lu() -> None:
    """K0 = 0 and no regularisation: the first pivot is zero, the banded LU takes over and
    the solve matches the dense augmented system."""
    assert kernels.available()  # else the LU serves anyway, and nothing is tested
    n, nb = 6, 1
    st = ip.WindowStructure(n, nb)
    width = st.width
    stiff = np.zeros((n, 2, width))
    stiff[:, 0] = [-1.0, 3.0, -3.0, 1.0]
    stiff[:, 1] = [1.0, 1.0, 1.0, 1.0]
    weight = np.ones((n, 2))
    layout = ip._AugmentedLayout(st, stiff, weight, ldl=True)
    upper = np.zeros((n, width * (width + 1) // 2))
    diagonal = np.zeros(st.n_vars)
    factor = ip._AugmentedFactor(layout, upper, diagonal, np.zeros((0, st.n_vars)))
    assert factor.ldl is None
    S = np.zeros((2 * n, st.n_vars))
    for j in range(n):
        S[2 * j:2 * j + 2, j:j + width] = stiff[j]
    rhs = np.random.default_rng(2).standard_normal(st.n_vars)
    dy, _ = factor.solve(rhs[:, None], np.zeros((0, 1)))
    np.testing.assert_allclose(S.T @ S @ dy[:, 0], rhs, rtol=1e-9, atol=1e-9)


def test_without_a_compiler_lapack_serves(monkeypatch: pytest.MonkeyPatch,
                                          tmp_path: Path) -> None:
    """No compiler: not available (no library written), and the band kernels run in NumPy."""
    monkeypatch.setenv("CC", "no-such-compiler-optgait")
    monkeypatch.setenv("OPTGAIT_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(kernels, "_library", None)
    monkeypatch.setattr(kernels, "_tried", False)
    assert not kernels.available()
    assert not list(tmp_path.rglob("*.so"))
    with pytest.raises(np.linalg.LinAlgError, match="not compiled"):
        kernels.BandLdl(np.ones((2, 2)))
    band = np.zeros((4, 2))
    kernels.add_windows(band, np.array([(0, 1, 0)], dtype=np.int64), np.ones((2, 1)), 2)
    np.testing.assert_array_equal(band[:, 1], [1.0, 0.0, 1.0, 0.0])


def test_a_failing_compiler_warns_once_and_lapack_serves(
        monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("CC", "false")
    monkeypatch.setenv("OPTGAIT_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(kernels, "_library", None)
    monkeypatch.setattr(kernels, "_tried", False)
    with pytest.warns(UserWarning, match="LAPACK"):
        assert not kernels.available()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert not kernels.available()  # decided once per process, warned once
    assert not list(tmp_path.rglob("*.so"))



def test_band_product_and_bad_arguments() -> None:
    """``symv`` against the dense product; arguments the C code could overrun are refused."""
    M = _quasi_definite(12, 8, 4, seed=3)
    band = _lower_band(M, 4)
    x = np.random.default_rng(1).standard_normal(len(M))
    for compiled in (True, False):
        np.testing.assert_allclose(kernels.symv(band, x, compiled), M @ x, rtol=1e-13,
                                   atol=1e-13)
    with pytest.raises(ValueError, match="outside"):
        kernels.add_windows(band, np.array([(17, 3, 0)]), np.ones((1, 1)), 1)
    with pytest.raises(ValueError, match="outside"):
        kernels.add_windows(band, np.array([(0, 5, 0)]), np.ones((1, 1)), 1)
    with pytest.raises(ValueError, match="outside"):
        kernels.add_windows(band, np.array([(0, 0, 1)]), np.ones((1, 1)), 1)
    with pytest.raises(ValueError, match="outside"):
        kernels.add_windows(band, np.array([(0, 0, 0)]), np.ones((21, 1)), 1)
    with pytest.raises(ValueError, match="scale of shape"):
        kernels.scale_symmetric(band, np.ones(3))
    with pytest.raises(ValueError, match="k >= 0"):
        kernels.BandLdl(np.zeros((3, 0)))
    with pytest.raises(ValueError, match="C-contiguous"):
        kernels.symv(np.asfortranarray(band), x)


def _active_rows(n: int, m: int, rng: np.random.Generator) -> np.ndarray:
    """Ascending flat indices of about half the (n, m) rows, some nodes with none."""
    active = rng.random((n, m)) < 0.5
    active[2] = False
    active[-1] = True
    return np.flatnonzero(active.ravel())


def test_row_steps_equal_the_passes_they_replace() -> None:
    """The compiled slack and multiplier steps equal, to the bit, the compiled ``J y`` taken
    at the active rows followed by NumPy's elementwise passes (the same roundings), and to
    rounding the NumPy form (whose ``J y`` is a BLAS product)."""
    assert kernels.available()
    rng = np.random.default_rng(8)
    n, nb, width, m = 40, 2, 8, 26
    jac_t = rng.standard_normal((n, width, m))
    dy = rng.standard_normal((n - 1) * nb + width)
    index = _active_rows(n, m, rng)
    sign = rng.choice([-1.0, 1.0], len(index))
    rp, lam, rc = (rng.standard_normal(len(index)) for _ in range(3))
    s = rng.uniform(0.1, 2.0, len(index))
    ds, dl = kernels.row_steps(jac_t, dy, nb, index, sign, rp, lam, s, rc)
    ds_ref = kernels.window_jy(jac_t, dy, nb).ravel()[index] * sign + rp
    np.testing.assert_array_equal(ds, ds_ref)
    np.testing.assert_array_equal(dl, -((lam * ds_ref + rc) / s))
    ds_np, dl_np = kernels.row_steps(jac_t, dy, nb, index, sign, rp, lam, s, rc, False)
    np.testing.assert_allclose(ds, ds_np, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(dl, dl_np, rtol=1e-12, atol=1e-12)
    for compiled in (True, False):
        with pytest.raises(ValueError, match="ascending"):
            kernels.row_steps(jac_t, dy, nb, index[::-1].copy(), sign, rp, lam, s, rc, compiled)
        with pytest.raises(ValueError, match="ascending"):
            bad = index.copy()
            bad[-1] = n * m
            kernels.row_steps(jac_t, dy, nb, bad, sign, rp, lam, s, rc, compiled)
    with pytest.raises(ValueError, match="rc of shape"):
        kernels.row_steps(jac_t, dy, nb, index, sign, rp, lam, s, rc[1:])


def _former_compiled_assembly(lay: ip._AugmentedLayout, upper: np.ndarray,
                              diagonal: np.ndarray) -> np.ndarray:
    """The augmented assembly as the separate compiled kernels and NumPy passes did it."""
    st, nb, n_blocks, block = lay.st, lay.nb, lay.n_blocks, lay.block
    band = lay.band
    band[:] = 0.0
    kernels.add_windows(band, lay.upper_pairs, upper, block)
    kernels.add_windows(band, lay.stiff_pairs, lay.stiff_scaled, block)
    diag = band[:, 0].reshape(n_blocks, block)
    diag[:st.n_nodes, nb:] = -1.0
    diag[st.n_nodes:, nb:] = 1.0
    diag[:, :nb] += diagonal.reshape(n_blocks, nb)
    k_diag = st.scatter(upper[:, lay.diagonal_entries] + lay.stiff_diagonal) + diagonal
    scale = np.ones(lay.size)
    scale.reshape(n_blocks, block)[:, :nb] = (
        1.0 / np.sqrt(np.maximum(np.abs(k_diag), 1e-300))).reshape(n_blocks, nb)
    kernels.scale_symmetric(band, scale)
    return scale


def test_the_augmented_assembly_equals_its_separate_passes() -> None:
    """One compiled call builds the scaled augmented band, its scale and its copy exactly as
    the separate kernels and NumPy passes did (to the bit, a NaN included), and the band is
    the dense ``[[K0, S^T], [S, -I]]`` of the node blocks, scaled."""
    assert kernels.available()
    rng = np.random.default_rng(9)
    n, nb = 7, 2
    st = ip.WindowStructure(n, nb)
    width = st.width
    stiff = rng.standard_normal((n, 2, width))
    weight = rng.uniform(0.5, 2.0, (n, 2))
    layout = ip._AugmentedLayout(st, stiff, weight, ldl=True)
    reference = ip._AugmentedLayout(st, stiff, weight, ldl=True)
    upper = rng.standard_normal((n, width * (width + 1) // 2))
    diagonal = rng.uniform(0.0, 1.0, st.n_vars)
    diagonal[3] = 0.0
    for values in (upper, np.where(np.arange(upper.size).reshape(upper.shape) == 5, np.nan,
                                   upper)):
        scale, largest = kernels.augmented_assemble(
            layout.band, layout.matrix, n, nb, layout.block, values, layout.upper_pairs,
            layout.stiff_scaled, layout.stiff_pairs, layout.diagonal_entries,
            layout.stiff_diagonal, diagonal)
        np.testing.assert_array_equal(scale, _former_compiled_assembly(reference, values,
                                                                       diagonal))
        np.testing.assert_array_equal(layout.band, reference.band)
        np.testing.assert_array_equal(layout.matrix, reference.band)
        np.testing.assert_array_equal(largest, np.max(np.abs(reference.band)))
    # The dense matrix from its definition: variables then each block's auxiliaries.
    order = [b * layout.block + q for b in range(layout.n_blocks) for q in range(nb)]
    aux = [b * layout.block + nb + q for b in range(n) for q in range(2)]
    dense = np.zeros((layout.size, layout.size))
    rows, cols = np.triu_indices(width)
    for j in range(n):
        block = np.zeros((width, width))
        block[rows, cols] = upper[j]
        block[cols, rows] = upper[j]
        idx = order[j * nb:j * nb + width]
        dense[np.ix_(idx, idx)] += block
        scaled = np.sqrt(weight[j])[:, None] * stiff[j]
        dense[np.ix_(aux[2 * j:2 * j + 2], idx)] = scaled
        dense[np.ix_(idx, aux[2 * j:2 * j + 2])] = scaled.T
    dense[order, order] += diagonal
    for b in range(layout.n_blocks):
        for q in range(nb, layout.block):
            dense[b * layout.block + q, b * layout.block + q] = -1.0 if b < n else 1.0
    k_full = np.zeros((st.n_vars, st.n_vars))
    for j in range(n):
        block = np.zeros((width, width))
        block[rows, cols] = upper[j]
        k_full[j * nb:j * nb + width, j * nb:j * nb + width] += np.diag(np.diag(block))
    k_diag = np.diag(k_full) + diagonal + st.scatter(np.einsum("nq,nqa->na", weight, stiff**2))
    expected_scale = np.ones(layout.size)
    expected_scale[order] = 1.0 / np.sqrt(np.maximum(np.abs(k_diag), 1e-300))
    kernels.augmented_assemble(layout.band, None, n, nb, layout.block, upper,
                               layout.upper_pairs, layout.stiff_scaled, layout.stiff_pairs,
                               layout.diagonal_entries, layout.stiff_diagonal, diagonal)
    np.testing.assert_allclose(layout.band, _lower_band(
        expected_scale[:, None] * dense * expected_scale[None, :], layout.k),
        rtol=1e-13, atol=1e-15)
    with pytest.raises(ValueError, match="do not fit"):
        kernels.augmented_assemble(layout.band, None, n, nb, layout.block, upper[:, :3],
                                   layout.upper_pairs, layout.stiff_scaled, layout.stiff_pairs,
                                   layout.diagonal_entries, layout.stiff_diagonal, diagonal)


def test_backward_error_parts_equal_numpy() -> None:
    """``max |M x - b|``, ``max |x|``, ``max |b|`` as NumPy computes them from ``symv``, to the
    bit, and NaN where an entry is NaN."""
    assert kernels.available()
    M = _quasi_definite(30, 20, 6, seed=4)
    band = _lower_band(M, 6)
    rng = np.random.default_rng(3)
    x, b = rng.standard_normal(len(M)), rng.standard_normal(len(M))
    expected = (float(np.max(np.abs(kernels.symv(band, x) - b))), float(np.max(np.abs(x))),
                float(np.max(np.abs(b))))
    assert kernels.backward_error_parts(band, x, b) == expected
    x[7] = np.nan
    parts = kernels.backward_error_parts(band, x, b)
    assert np.isnan(parts[0]) and np.isnan(parts[1]) and parts[2] == expected[2]
    with pytest.raises(ValueError, match="x of shape"):
        kernels.backward_error_parts(band, x[1:], b)
    # Several solutions in one pass over the band (a pair and an odd one out): each one's
    # parts, NaN included.
    xs, bs = rng.standard_normal((3, len(M))), rng.standard_normal((3, len(M)))
    xs[1, 4] = bs[2, 9] = np.nan  # (the pair's second solution; the odd one's right side)
    for got, c in zip(kernels.backward_error_columns(band, xs, bs), range(3), strict=True):
        np.testing.assert_array_equal(got, kernels.backward_error_parts(band, xs[c], bs[c]))
    with pytest.raises(ValueError, match="solutions and right-hand sides"):
        kernels.backward_error_columns(band, xs, bs[:2])


def test_the_folded_assembly_equals_its_separate_passes() -> None:
    """One compiled call equals, to the bit, the compiled additions, NumPy's diagonal and
    square root and the compiled scaling it replaces; a diagonal that is not positive
    (or NaN) is reported, not scaled."""
    assert kernels.available()
    rng = np.random.default_rng(10)
    n_nodes, step, k = 12, 2, 5
    n = n_nodes * step + k
    pairs = np.array([(0, 0, 0), (0, 2, 1), (1, 4, 2), (2, 1, 3), (1, 0, 4)], dtype=np.int64)
    values = rng.standard_normal((n_nodes, 5))
    diagonal = rng.uniform(5.0, 6.0, n)
    band = np.zeros((n, k + 1))
    d = kernels.folded_assemble(band, pairs, values, step, diagonal)
    reference = np.zeros((n, k + 1))
    kernels.add_windows(reference, pairs, values, step)
    reference[:, 0] += diagonal
    d_ref = 1.0 / np.sqrt(reference[:, 0])
    kernels.scale_symmetric(reference, d_ref)
    assert d is not None
    np.testing.assert_array_equal(d, d_ref)
    np.testing.assert_array_equal(band, reference)
    for bad in (-1e3, np.nan):
        diagonal[4] = bad
        assert kernels.folded_assemble(band, pairs, values, step, diagonal) is None
    with pytest.raises(ValueError, match="outside"):
        kernels.folded_assemble(band, pairs, values[:, :2], step, diagonal)


def test_block_spread_and_gather_move_the_variables_and_scale_them() -> None:
    """The variables' vectors into scaled augmented columns (zero auxiliaries) and back,
    as the NumPy reshapes and products do it, to the bit."""
    assert kernels.available()
    rng = np.random.default_rng(11)
    n_blocks, nb, block = 6, 2, 4
    scale = rng.uniform(0.5, 2.0, n_blocks * block)
    for rhs in (rng.standard_normal(n_blocks * nb), rng.standard_normal((n_blocks * nb, 3))):
        columns = rhs.reshape(len(rhs), -1)
        full = np.zeros((n_blocks * block, columns.shape[1]))
        full.reshape(n_blocks, block, -1)[:, :nb] = columns.reshape(n_blocks, nb, -1)
        full *= scale[:, None]
        work, keep = kernels.block_spread(rhs, scale, nb, block, keep=True)
        np.testing.assert_array_equal(work, full.T)
        assert keep is not None
        np.testing.assert_array_equal(keep, full.T)
        back = kernels.block_gather(work, scale, nb, block)
        expected = (full * scale[:, None]).reshape(n_blocks, block, -1)[:, :nb]
        np.testing.assert_array_equal(back, expected.reshape(n_blocks * nb, -1))
    with pytest.raises(ValueError, match="right-hand sides"):
        kernels.block_spread(np.ones(7), scale, nb, block)
    with pytest.raises(ValueError, match="columns"):
        kernels.block_gather(np.ones((2, 7)), scale, nb, block)


@pytest.mark.parametrize("seed", range(6))
def test_row_residuals_and_steps_accepted_equal_numpy_to_the_bit(seed: int) -> None:
    """The fused residuals (NumPy's pairwise sums and maxima from 0), the accepted slacks
    and multipliers (maximum, clip), the affine complementarity and the step ratio equal
    the NumPy passes to the bit, NaN included, on lengths from a few rows (a plain sum) to
    several pairwise blocks."""
    assert kernels.available()
    rng = np.random.default_rng(seed)
    n, m = (3, 2) if seed == 0 else (int(rng.integers(20, 400)), int(rng.integers(5, 30)))
    r = rng.standard_normal((n, m)) * 10.0 ** rng.uniform(-3, 3, (n, m))
    index = np.flatnonzero(rng.random(n * m) < 0.6)
    k = len(index)
    sign, bound = rng.choice([-1.0, 1.0], k), rng.standard_normal(k)
    s, lam = rng.uniform(1e-9, 3.0, k), rng.uniform(1e-9, 3.0, k) * 10.0 ** rng.uniform(-5, 5, k)
    ds, dl = rng.standard_normal(k), rng.standard_normal(k)
    if seed >= 4 and k > 3:  # NaN: in a row, a multiplier and the steps
        r.ravel()[index[k // 2]] = np.nan
        lam[1], ds[2], dl[3] = np.nan, np.nan, np.nan
    got = kernels.row_residuals(r, index, sign, bound, s, lam)
    ref = kernels.row_residuals(r, index, sign, bound, s, lam, compiled=False)
    for name in ("c", "rp", "comp", "bound_viol", "comp_sum", "lam_max", "rp_abs_sum",
                 "rp_abs_max", "lam_sum", "comp_max"):
        np.testing.assert_array_equal(getattr(got, name), getattr(ref, name), err_msg=name)
    np.testing.assert_array_equal(ref.comp_sum, np.sum(s * lam))  # the reference: np.sum
    for mu, alpha in ((0.0, 1.0), (1e-3, 0.37), (1e-9, 1.0)):
        got_s, got_lam = kernels.accept_rows(s, ds, lam, dl, alpha, 0.81, mu, 1e10)
        ref_s, ref_lam = kernels.accept_rows(s, ds, lam, dl, alpha, 0.81, mu, 1e10, False)
        np.testing.assert_array_equal(got_s, ref_s)
        np.testing.assert_array_equal(got_lam, ref_lam)
        for a_p in (1.0, 0.37):
            np.testing.assert_array_equal(
                kernels.affine_complementarity(s, ds, lam, dl, a_p, alpha),
                kernels.affine_complementarity(s, ds, lam, dl, a_p, alpha, compiled=False))
    for step, value in ((ds, s), (dl, lam), (np.abs(ds), s)):
        np.testing.assert_array_equal(kernels.min_ratio(step, value),
                                      np.min(step / value, initial=0.0))
        np.testing.assert_array_equal(kernels.quotient_sum(step, value),
                                      np.sum(step / value))
    with pytest.raises(ValueError, match="row indices"):
        kernels.row_residuals(r, np.array([n * m]), sign[:1], bound[:1], s[:1], lam[:1])


def test_place_equals_numpy_assignment() -> None:
    """Active-row values (signed or not) placed into the (n, m) layout as NumPy's fancy
    assignment places them; the other entries untouched; an index outside is refused."""
    assert kernels.available()
    rng = np.random.default_rng(12)
    index = np.flatnonzero(rng.random(40 * 7) < 0.5)
    values, sign = rng.standard_normal(len(index)), rng.choice([-1.0, 1.0], len(index))
    for signed in (None, sign):
        out = np.full((40, 7), 3.0)
        expected = out.copy()
        expected.ravel()[index] = values if signed is None else signed * values
        np.testing.assert_array_equal(kernels.place(values, index, out, signed), expected)
        np.testing.assert_array_equal(out, expected)
    with pytest.raises(ValueError, match="row indices"):
        kernels.place(values[:1], np.array([40 * 7]), out)


def test_pointer_of_an_array_is_numpys() -> None:
    """The kernels' fast data address equals NumPy's, for writable, read-only and empty
    arrays (the last two by NumPy's own attribute)."""
    frozen = np.zeros(5)
    frozen.flags.writeable = False
    for array in (np.zeros(5), np.zeros((3, 4)), np.zeros(4, dtype=np.int64), np.zeros(0),
                  frozen):
        assert kernels._ptr(array) == array.ctypes.data


def test_rhs_weights_and_scatter_equal_numpy() -> None:
    """The right-hand side's weights placed into the (n, m) layout, and the windows'
    vectors summed into the variable vector with ``rd`` and the held variables, as the
    NumPy passes (and WindowStructure.scatter) compute them, to the bit."""
    assert kernels.available()
    rng = np.random.default_rng(13)
    n, m, nb = 30, 6, 2
    st = ip.WindowStructure(n, nb)
    index = np.flatnonzero(rng.random(n * m) < 0.5)
    k = len(index)
    sign = rng.choice([-1.0, 1.0], k)
    lam, rp, rc = (rng.standard_normal(k) for _ in range(3))
    s = rng.uniform(0.1, 2.0, k)
    got = kernels.rhs_weights(index, sign, lam, rp, rc, s, np.zeros((n, m)))
    ref = kernels.rhs_weights(index, sign, lam, rp, rc, s, np.zeros((n, m)), compiled=False)
    np.testing.assert_array_equal(got, ref)
    local, rd = rng.standard_normal((n, st.width)), rng.standard_normal(st.n_vars)
    fixed = np.array([0, 5, st.n_vars - 1])
    expected = -(st.scatter(local) + rd)
    expected[fixed] = 0.0
    for compiled in (True, False):
        np.testing.assert_array_equal(kernels.scatter_rhs(local, nb, rd, fixed, compiled),
                                      expected)
    with pytest.raises(ValueError, match="do not fit"):
        kernels.scatter_rhs(local, nb, rd[:-3], fixed)
    with pytest.raises(ValueError, match="row indices"):
        kernels.rhs_weights(np.array([n * m]), sign[:1], lam[:1], rp[:1], rc[:1], s[:1],
                            np.zeros((n, m)))


def test_window_scatter_equals_the_structure_scatter() -> None:
    """The compiled sum of the windows' vectors equals WindowStructure.scatter to the bit."""
    assert kernels.available()
    st = ip.WindowStructure(25, 3)
    local = np.random.default_rng(14).standard_normal((25, st.width))
    for compiled in (True, False):
        np.testing.assert_array_equal(kernels.window_scatter(local, 3, st.n_vars, compiled),
                                      st.scatter(local))
    with pytest.raises(ValueError, match="fit"):
        kernels.window_scatter(local, 3, st.n_vars - 1)
