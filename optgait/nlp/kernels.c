/* The compiled kernels of optgait's banded interior point (optgait.nlp.kernels).
 *
 * Symmetric band matrices are stored as their lower band by columns: column j of the n x n
 * matrix M is a[j (k + 1) .. j (k + 1) + k], a[j (k + 1) + d] = M[j + d, j] for d = 0 .. k
 * (entries past the last row unused). The LDL^T factorisation overwrites it in place:
 * a[j (k + 1)] = D[j], a[j (k + 1) + d] = L[j + d, j]. Sizes and indices are 64-bit.
 */
#include <math.h>
#include <stdint.h>

/* The loops over independent entries also in an AVX2 version, chosen when the library is
 * loaded (GCC's function multiversioning, glibc on x86-64): wider vectors, the same
 * operations on each entry (no fused multiply-add), so the same results to the bit. */
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__GLIBC__)
#define WIDE __attribute__((target_clones("avx2", "default")))
#else
#define WIDE
#endif

/* Factorises M = L D L^T. Returns 0, or j + 1 when the pivot D[j] is zero or not finite (the
 * factorisation stops there). *negative: the number of negative pivots, which is the number
 * of negative eigenvalues of M (Sylvester's law of inertia). */
WIDE int64_t optgait_band_ldlt(int64_t n, int64_t k, double *a, int64_t *negative) {
    int64_t neg = 0;
    for (int64_t j = 0; j < n; ++j) {
        double *col = a + j * (k + 1);
        double pivot = col[0];
        if (pivot == 0.0 || !isfinite(pivot)) {
            *negative = neg;
            return j + 1;
        }
        if (pivot < 0.0) {
            ++neg;
        }
        int64_t m = n - 1 - j < k ? n - 1 - j : k;
        double inverse = 1.0 / pivot;
        /* The trailing block loses col col^T / pivot: column j + i, rows j + i .. j + m. */
        for (int64_t i = 1; i <= m; ++i) {
            double factor = col[i] * inverse;
            double *target = a + (j + i) * (k + 1) - i; /* target[t] = M[j + t, j + i] */
            for (int64_t t = i; t <= m; ++t) {
                target[t] -= factor * col[t];
            }
        }
        for (int64_t i = 1; i <= m; ++i) {
            col[i] *= inverse;
        }
    }
    *negative = neg;
    return 0;
}

/* Solves M x = b for r right-hand sides in place; b holds them one after the other
 * (b[c n + i] = entry i of right-hand side c). All right-hand sides advance together, so
 * the factors, larger than the caches on fine grids, are read once per sweep. */
WIDE void optgait_band_ldlt_solve(int64_t n, int64_t k, const double *a, int64_t r, double *b) {
    for (int64_t j = 0; j < n; ++j) { /* L z = b, by columns of L */
        const double *col = a + j * (k + 1);
        int64_t m = n - 1 - j < k ? n - 1 - j : k;
        for (int64_t c = 0; c < r; ++c) {
            double *x = b + c * n;
            double xj = x[j];
            for (int64_t i = 1; i <= m; ++i) {
                x[j + i] -= col[i] * xj;
            }
        }
    }
    for (int64_t c = 0; c < r; ++c) {
        double *x = b + c * n;
        for (int64_t j = 0; j < n; ++j) {
            x[j] /= a[j * (k + 1)];
        }
    }
    for (int64_t j = n - 1; j >= 0; --j) { /* L^T x = z, a dot product per row of L^T */
        const double *col = a + j * (k + 1);
        int64_t m = n - 1 - j < k ? n - 1 - j : k;
        for (int64_t c = 0; c < r; ++c) {
            double *x = b + c * n;
            double sum = x[j];
            for (int64_t i = 1; i <= m; ++i) {
                sum -= col[i] * x[j + i];
            }
            x[j] = sum;
        }
    }
}

/* The largest |v[i]| (NaN where an entry is NaN, as NumPy's max). */
static double abs_max(int64_t n, const double *v) {
    double best = 0.0;
    int nan = 0;
    for (int64_t i = 0; i < n; ++i) {
        double t = fabs(v[i]);
        nan |= isnan(t);
        best = t > best ? t : best;
    }
    return nan ? NAN : best;
}

/* y = M x for the (unfactorised) band. */
void optgait_band_symv(int64_t n, int64_t k, const double *a, const double *x, double *y) {
    for (int64_t j = 0; j < n; ++j) {
        y[j] = 0.0;
    }
    for (int64_t j = 0; j < n; ++j) {
        const double *col = a + j * (k + 1);
        int64_t m = n - 1 - j < k ? n - 1 - j : k;
        double sum = col[0] * x[j];
        for (int64_t d = 1; d <= m; ++d) {
            sum += col[d] * x[j + d];  /* M[j, j + d] x[j + d] */
            y[j + d] += col[d] * x[j]; /* M[j + d, j] x[j] */
        }
        y[j] += sum;
    }
}

/* out[0] = max |y - b|, out[1] = max |x|, out[2] = max |b|; NaN where NumPy's max would be. */
static void residual_parts(int64_t n, const double *x, const double *b, const double *y,
                           double *out) {
    double best = 0.0;
    int nan = 0;
    for (int64_t i = 0; i < n; ++i) {
        double t = fabs(y[i] - b[i]);
        nan |= isnan(t);
        best = t > best ? t : best;
    }
    out[0] = nan ? NAN : best;
    out[1] = abs_max(n, x);
    out[2] = abs_max(n, b);
}

/* The backward error's parts of a solution x of M x = b: out[0] = max |M x - b| (M x as
 * optgait_band_symv sums it, into y), out[1] = max |x|, out[2] = max |b|; NaN where NumPy's
 * max would be. */
void optgait_band_residual(int64_t n, int64_t k, const double *a, const double *x,
                           const double *b, double *y, double *out) {
    optgait_band_symv(n, k, a, x, y);
    residual_parts(n, x, b, y, out);
}

/* optgait_band_residual for r solutions at once: x, b and y hold r vectors one after the
 * other (x[c n + i]), out[3 c .. 3 c + 2] the parts of solution c. Solutions go in pairs,
 * each column of the band read once for both: their two sums are independent chains that
 * the CPU overlaps (one solution's chain alone waits on each addition). Each product is
 * summed as optgait_band_symv sums it, so every part equals optgait_band_residual's. */
void optgait_band_residual_columns(int64_t n, int64_t k, const double *a, int64_t r,
                                   const double *x, const double *b, double *y, double *out) {
    for (int64_t t = 0; t < r * n; ++t) {
        y[t] = 0.0;
    }
    int64_t c = 0;
    for (; c + 1 < r; c += 2) {
        const double *x0 = x + c * n, *x1 = x0 + n;
        double *y0 = y + c * n, *y1 = y0 + n;
        for (int64_t j = 0; j < n; ++j) {
            const double *col = a + j * (k + 1);
            int64_t m = n - 1 - j < k ? n - 1 - j : k;
            double x0j = x0[j], x1j = x1[j];
            double sum0 = col[0] * x0j, sum1 = col[0] * x1j;
            for (int64_t d = 1; d <= m; ++d) {
                sum0 += col[d] * x0[j + d];
                sum1 += col[d] * x1[j + d];
                y0[j + d] += col[d] * x0j;
                y1[j + d] += col[d] * x1j;
            }
            y0[j] += sum0;
            y1[j] += sum1;
        }
    }
    if (c < r) { /* an odd one out */
        optgait_band_symv(n, k, a, x + c * n, y + c * n);
    }
    for (c = 0; c < r; ++c) {
        residual_parts(n, x + c * n, b + c * n, y + c * n, out + 3 * c);
    }
}

/* Adds per-node values into the band: for node j = 0 .. n_nodes - 1 and pair e,
 * a[(pairs[3e] + j step) (k + 1) + pairs[3e + 1]] += values[j stride + pairs[3e + 2]],
 * i.e. entry (column + distance, column) of the matrix, the column moving by step per node.
 * The caller checks that every pair stays inside the band and the values. */
void optgait_band_add(int64_t n_nodes, int64_t step, int64_t k, int64_t n_pairs,
                      const int64_t *pairs, int64_t stride, const double *values, double *a) {
    for (int64_t j = 0; j < n_nodes; ++j) {
        const double *v = values + j * stride;
        double *node = a + j * step * (k + 1);
        for (int64_t e = 0; e < n_pairs; ++e) {
            node[pairs[3 * e] * (k + 1) + pairs[3 * e + 1]] += v[pairs[3 * e + 2]];
        }
    }
}

/* M <- diag(scale) M diag(scale) in the band. */
void optgait_band_scale(int64_t n, int64_t k, double *a, const double *scale) {
    for (int64_t j = 0; j < n; ++j) {
        double *col = a + j * (k + 1);
        int64_t m = n - 1 - j < k ? n - 1 - j : k;
        for (int64_t d = 0; d <= m; ++d) {
            col[d] *= scale[j] * scale[j + d];
        }
    }
}

/* Node windows and their row Jacobians. Node j's window is y[j nb .. j nb + width - 1];
 * jac_t[(j width + a) m + i] = d r_{j,i} / d y_{j nb + a} (the transposed Jacobians, each
 * node's (width, m) block after the other's). */

/* out[j m + i] = sum_a y[j nb + a] jac_t[j, a, i] for every node j: J y per node. */
WIDE void optgait_window_jy(int64_t n, int64_t nb, int64_t width, int64_t m, const double *jac_t,
                       const double *y, double *out) {
    for (int64_t j = 0; j < n; ++j) {
        const double *block = jac_t + j * width * m;
        const double *yj = y + j * nb;
        double *target = out + j * m;
        for (int64_t i = 0; i < m; ++i) {
            target[i] = 0.0;
        }
        for (int64_t a = 0; a < width; ++a) {
            const double *row = block + a * m;
            double ya = yj[a];
            for (int64_t i = 0; i < m; ++i) {
                target[i] += ya * row[i];
            }
        }
    }
}

/* The active rows of node rows (n, m): row e is the flat index index[e] = j m + i. The
 * kernels below walk them node by node, without an integer division per row. */

/* The steps of the active rows' slacks and multipliers along dy (the interior point's
 * _Newton.steps): row e changes by dc = sum_a y[j nb + a] jac_t[j, a, i] (a ascending from
 * 0, as optgait_window_jy); ds[e] = dc sign[e] + rp[e], dl[e] = -((lam[e] ds[e] + rc[e]) /
 * s[e]). Nodes without active rows are not read. scratch holds m entries (one node's dc).
 * Returns 0, or 1 (nothing written past the row found) where the indices are not strictly
 * ascending or not in 0 .. n m - 1. */
WIDE int64_t optgait_row_steps(int64_t n, int64_t nb, int64_t width, int64_t m,
                          const double *jac_t, const double *y, int64_t n_active,
                          const int64_t *index, const double *sign, const double *rp,
                          const double *lam, const double *s, const double *rc,
                          double *scratch, double *ds, double *dl) {
    int64_t node = -1, previous = -1;
    for (int64_t e = 0; e < n_active; ++e) {
        int64_t flat = index[e];
        if (flat <= previous || flat >= n * m) {
            return 1;
        }
        previous = flat;
        if (flat >= (node + 1) * m) { /* a new node: its J y, all its rows at once */
            node = flat / m;
            const double *block = jac_t + node * width * m;
            const double *yj = y + node * nb;
            for (int64_t i = 0; i < m; ++i) {
                scratch[i] = 0.0;
            }
            for (int64_t a = 0; a < width; ++a) {
                const double *row = block + a * m;
                double ya = yj[a];
                for (int64_t i = 0; i < m; ++i) { /* (vectorised over i) */
                    scratch[i] += ya * row[i];
                }
            }
        }
        double d = scratch[flat - node * m] * sign[e] + rp[e];
        ds[e] = d;
        dl[e] = -((lam[e] * d + rc[e]) / s[e]);
    }
    return 0;
}

/* The augmented Newton matrix of the interior point (_AugmentedFactor._assemble), scaled,
 * into the lower band a (size = n_blocks block, k + 1), the same operations in the same
 * order as the NumPy passes: a zeroed; for every node j, upper[j, e] added at the pairs
 * upper_pairs (column, distance, entry) and stiff[j, e] at stiff_pairs, columns moving by
 * block per node (the two touch distinct entries: variable-variable and
 * variable-auxiliary); the auxiliaries' diagonal -1 (1 for blocks past the last node); the
 * variables' diagonal plus diagonal (n_blocks nb); scale = 1 / sqrt(max(|k_diag|, 1e-300))
 * at the variables (1 at the auxiliaries) with k_diag the scatter of upper[j, diag_entry[c]]
 * + stiff_diagonal[j, c] over the windows (c = 0 .. width - 1, then j) plus diagonal; then
 * a <- diag(scale) a diag(scale), copied into copy unless it is NULL. Returns the largest
 * |entry| of the band (NaN where one is NaN). The caller checks that every pair stays
 * inside the band and the values. */
double optgait_augmented_assemble(int64_t n_nodes, int64_t nb, int64_t width, int64_t block,
                                  int64_t n_blocks, int64_t k, int64_t n_upper,
                                  const int64_t *upper_pairs, int64_t upper_stride,
                                  const double *upper, int64_t n_stiff,
                                  const int64_t *stiff_pairs, int64_t stiff_stride,
                                  const double *stiff, const int64_t *diag_entry,
                                  const double *stiff_diagonal, const double *diagonal,
                                  double *k_diag, double *scale, double *a, double *copy) {
    int64_t size = n_blocks * block, n_vars = n_blocks * nb;
    for (int64_t t = 0; t < size * (k + 1); ++t) {
        a[t] = 0.0;
    }
    for (int64_t j = 0; j < n_nodes; ++j) {
        double *node = a + j * block * (k + 1);
        const double *u = upper + j * upper_stride;
        for (int64_t e = 0; e < n_upper; ++e) {
            const int64_t *p = upper_pairs + 3 * e;
            node[p[0] * (k + 1) + p[1]] += u[p[2]];
        }
        const double *v = stiff + j * stiff_stride;
        for (int64_t e = 0; e < n_stiff; ++e) {
            const int64_t *p = stiff_pairs + 3 * e;
            node[p[0] * (k + 1) + p[1]] += v[p[2]];
        }
    }
    for (int64_t b = 0; b < n_blocks; ++b) {
        double *diag = a + b * block * (k + 1);
        for (int64_t q = nb; q < block; ++q) {
            diag[q * (k + 1)] = b < n_nodes ? -1.0 : 1.0;
        }
        for (int64_t q = 0; q < nb; ++q) {
            diag[q * (k + 1)] += diagonal[b * nb + q];
        }
    }
    for (int64_t t = 0; t < n_vars; ++t) {
        k_diag[t] = 0.0;
    }
    for (int64_t c = 0; c < width; ++c) {
        for (int64_t j = 0; j < n_nodes; ++j) {
            k_diag[c + j * nb] += upper[j * upper_stride + diag_entry[c]]
                                  + stiff_diagonal[j * width + c];
        }
    }
    for (int64_t b = 0; b < n_blocks; ++b) {
        for (int64_t q = 0; q < block; ++q) {
            double value = 1.0;
            if (q < nb) {
                double t = fabs(k_diag[b * nb + q] + diagonal[b * nb + q]);
                value = 1.0 / sqrt(t > 1e-300 || isnan(t) ? t : 1e-300); /* np.maximum */
            }
            scale[b * block + q] = value;
        }
    }
    double best = 0.0; /* the largest |entry|, the rest of the band being zero */
    int nan = 0;
    for (int64_t j = 0; j < size; ++j) {
        double *col = a + j * (k + 1);
        int64_t m = size - 1 - j < k ? size - 1 - j : k;
        for (int64_t d = 0; d <= m; ++d) {
            col[d] *= scale[j] * scale[j + d];
            double t = fabs(col[d]);
            nan |= isnan(t);
            best = t > best ? t : best;
        }
        if (copy) {
            double *target = copy + j * (k + 1);
            for (int64_t d = 0; d <= k; ++d) {
                target[d] = col[d];
            }
        }
    }
    return nan ? NAN : best;
}

/* The Newton matrix K of the folded form (the interior point's _FoldedFactor), scaled to a
 * unit diagonal, into the lower band a (n, k + 1), as these passes do it: a zeroed; the
 * node values added as optgait_band_add adds them; diagonal (n) added to the diagonal;
 * d = 1 / sqrt(diagonal of a) and a <- diag(d) a diag(d) (optgait_band_scale). Returns 0,
 * or 1 where an entry of the diagonal is not positive (or NaN; d and the scaling are then
 * not computed). The caller checks the pairs as for optgait_band_add. */
int64_t optgait_folded_assemble(int64_t n, int64_t n_nodes, int64_t step, int64_t k,
                                int64_t n_pairs, const int64_t *pairs, int64_t stride,
                                const double *values, const double *diagonal, double *d,
                                double *a) {
    for (int64_t t = 0; t < n * (k + 1); ++t) {
        a[t] = 0.0;
    }
    optgait_band_add(n_nodes, step, k, n_pairs, pairs, stride, values, a);
    int64_t positive = 1;
    for (int64_t j = 0; j < n; ++j) {
        double value = a[j * (k + 1)] + diagonal[j];
        a[j * (k + 1)] = value;
        positive &= value > 0.0;
    }
    if (!positive) {
        return 1;
    }
    for (int64_t j = 0; j < n; ++j) {
        d[j] = 1.0 / sqrt(a[j * (k + 1)]);
    }
    optgait_band_scale(n, k, a, d);
    return 0;
}

/* Vectors of the augmented layout (n_blocks blocks of nb variables and block - nb
 * auxiliaries) from and to vectors of the variables alone, scaled: right-hand sides
 * rhs (n_blocks nb, r) to work (r, n_blocks block), work[c, b block + q] = rhs[b nb + q, c]
 * scale[b block + q] (0 scale at the auxiliaries), also into keep unless it is NULL. */
void optgait_block_spread(int64_t n_blocks, int64_t nb, int64_t block, int64_t r,
                          const double *rhs, const double *scale, double *work,
                          double *keep) {
    int64_t size = n_blocks * block;
    for (int64_t c = 0; c < r; ++c) {
        for (int64_t b = 0; b < n_blocks; ++b) {
            for (int64_t q = 0; q < block; ++q) {
                double v = q < nb ? rhs[(b * nb + q) * r + c] : 0.0;
                int64_t t = b * block + q;
                work[c * size + t] = v * scale[t];
                if (keep) {
                    keep[c * size + t] = work[c * size + t];
                }
            }
        }
    }
}

/* And back: out[b nb + q, c] = x[c, b block + q] scale[b block + q] (the variables). */
void optgait_block_gather(int64_t n_blocks, int64_t nb, int64_t block, int64_t r,
                          const double *x, const double *scale, double *out) {
    int64_t size = n_blocks * block;
    for (int64_t b = 0; b < n_blocks; ++b) {
        for (int64_t q = 0; q < nb; ++q) {
            int64_t t = b * block + q;
            for (int64_t c = 0; c < r; ++c) {
                out[(b * nb + q) * r + c] = x[c * size + t] * scale[t];
            }
        }
    }
}

/* The sum of a[0 .. n - 1] as NumPy's add.reduce sums a contiguous float64 array (pairwise,
 * numpy/_core/src/umath/loops_utils.h.src): blocks of at most 128 summed by eight running
 * sums, halves (multiples of 8) summed recursively. The same roundings as np.sum. */
static double pairwise_sum(const double *a, int64_t n) {
    if (n < 8) {
        double res = 0.0;
        for (int64_t i = 0; i < n; ++i) {
            res += a[i];
        }
        return res;
    }
    if (n <= 128) {
        double r[8];
        for (int j = 0; j < 8; ++j) {
            r[j] = a[j];
        }
        int64_t i = 8;
        for (; i < n - (n % 8); i += 8) {
            for (int j = 0; j < 8; ++j) {
                r[j] += a[i + j];
            }
        }
        double res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        for (; i < n; ++i) {
            res += a[i];
        }
        return res;
    }
    int64_t half = n / 2;
    half -= half % 8;
    return pairwise_sum(a, half) + pairwise_sum(a + half, n - half);
}

/* The largest v[i] and 0 (NaN where an entry is NaN), as np.max(v, initial=0.0). */
static double max_from_zero(int64_t n, const double *v, double sign) {
    double best = 0.0;
    int nan = 0;
    for (int64_t i = 0; i < n; ++i) {
        double t = sign * v[i];
        nan |= isnan(t);
        best = t > best ? t : best;
    }
    return nan ? NAN : best;
}

/* The interior point's residuals of the active rows at an iterate (_Solver.linearise):
 * c = sign (r[index] - bound), rp = c - s, comp = s lam, and
 * out = [max(-c, 0), sum comp, max(lam, 0), sum |rp|, max(|rp|, 0), sum lam, max(comp, 0)]
 * (sums as np.sum, maxima as np.max with initial 0, NaN propagating); scratch holds
 * n_active entries (|rp|). The caller checks that every index is inside r. */
void optgait_row_residuals(int64_t n_active, const int64_t *index, const double *r,
                           const double *sign, const double *bound, const double *s,
                           const double *lam, double *c, double *rp, double *comp,
                           double *scratch, double *out) {
    for (int64_t e = 0; e < n_active; ++e) {
        double ce = sign[e] * (r[index[e]] - bound[e]);
        c[e] = ce;
        rp[e] = ce - s[e];
        comp[e] = s[e] * lam[e];
        scratch[e] = fabs(rp[e]);
    }
    out[0] = max_from_zero(n_active, c, -1.0);
    out[1] = pairwise_sum(comp, n_active);
    out[2] = max_from_zero(n_active, lam, 1.0);
    out[3] = pairwise_sum(scratch, n_active);
    out[4] = max_from_zero(n_active, scratch, 1.0);
    out[5] = pairwise_sum(lam, n_active);
    out[6] = max_from_zero(n_active, comp, 1.0);
}

/* The next slacks and multipliers (_Solver._accept): s+ = max(s + alpha ds, 1e-20),
 * lam+ = lam + a_d dl, then (mu > 0) clipped to [mu / (kappa s+), (kappa mu) / s+] and
 * lam+ = max(lam+, 1e-20), with NumPy's NaN rules for maximum and clip (a NaN operand gives
 * NaN). */
void optgait_accept_rows(int64_t n, const double *s, const double *ds, const double *lam,
                         const double *dl, double alpha, double a_d, double mu, double kappa,
                         double *s_next, double *lam_next) {
    double kappa_mu = kappa * mu;
    for (int64_t e = 0; e < n; ++e) {
        double se = s[e] + alpha * ds[e];
        se = (isnan(se) || se >= 1e-20) ? se : 1e-20;
        s_next[e] = se;
        double le = lam[e] + a_d * dl[e];
        if (mu > 0.0) {
            double lo = mu / (kappa * se), hi = kappa_mu / se;
            le = isnan(le) ? le : (le > lo ? le : lo);
            le = isnan(le) ? le : (le < hi ? le : hi);
        }
        lam_next[e] = (isnan(le) || le >= 1e-20) ? le : 1e-20;
    }
}

/* min(0, min_i step[i] / value[i]) (NaN where a quotient is NaN), as
 * np.min(step / value, initial=0.0): the fraction-to-the-boundary rule's ratio. */
double optgait_min_ratio(int64_t n, const double *step, const double *value) {
    double best = 0.0;
    int nan = 0;
    for (int64_t i = 0; i < n; ++i) {
        double t = step[i] / value[i];
        nan |= isnan(t);
        best = t < best ? t : best;
    }
    return nan ? NAN : best;
}

/* sum_i (s[i] + a_p ds[i]) (lam[i] + a_d dl[i]) summed as np.sum (pairwise; the products
 * into scratch, n entries): the affine step's complementarity. */
double optgait_affine_complementarity(int64_t n, const double *s, const double *ds,
                                      const double *lam, const double *dl, double a_p,
                                      double a_d, double *scratch) {
    for (int64_t i = 0; i < n; ++i) {
        scratch[i] = (s[i] + a_p * ds[i]) * (lam[i] + a_d * dl[i]);
    }
    return pairwise_sum(scratch, n);
}

/* sum_i step[i] / value[i], summed as np.sum (pairwise; the quotients into scratch). */
double optgait_quotient_sum(int64_t n, const double *step, const double *value,
                            double *scratch) {
    for (int64_t i = 0; i < n; ++i) {
        scratch[i] = step[i] / value[i];
    }
    return pairwise_sum(scratch, n);
}

/* out[index[e]] = values[e] (times sign[e] unless sign is NULL): active-row values into the
 * (n, m) layout. Returns 0, or 1 (nothing written past the row found) where an index is not
 * in 0 .. size - 1. */
int64_t optgait_place(int64_t n_active, const int64_t *index, const double *values,
                      const double *sign, int64_t size, double *out) {
    for (int64_t e = 0; e < n_active; ++e) {
        int64_t flat = index[e];
        if (flat < 0 || flat >= size) {
            return 1;
        }
        out[flat] = sign ? sign[e] * values[e] : values[e];
    }
    return 0;
}

/* The Newton right-hand side's row weights into the (n, m) layout (the interior point's
 * _Newton.rhs): out[index[e]] = sign[e] (((lam[e] rp[e]) + rc[e]) / s[e]). Returns 0, or 1
 * where an index is not in 0 .. size - 1. */
int64_t optgait_rhs_weights(int64_t n_active, const int64_t *index, const double *sign,
                            const double *lam, const double *rp, const double *rc,
                            const double *s, int64_t size, double *out) {
    for (int64_t e = 0; e < n_active; ++e) {
        int64_t flat = index[e];
        if (flat < 0 || flat >= size) {
            return 1;
        }
        out[flat] = sign[e] * ((lam[e] * rp[e] + rc[e]) / s[e]);
    }
    return 0;
}

/* out = -(scatter(local) + rd), 0 at the held variables: the windows' sums local (n, width)
 * added into a zeroed vector as WindowStructure.scatter adds them (c = 0 .. width - 1, then
 * the nodes), then rd (n_vars) added and the sign changed. The caller checks the sizes and
 * the held indices. */
void optgait_scatter_rhs(int64_t n, int64_t nb, int64_t width, const double *local,
                         int64_t n_vars, const double *rd, int64_t n_fixed,
                         const int64_t *fixed, double *out) {
    for (int64_t v = 0; v < n_vars; ++v) {
        out[v] = 0.0;
    }
    for (int64_t c = 0; c < width; ++c) {
        for (int64_t j = 0; j < n; ++j) {
            out[c + j * nb] += local[j * width + c];
        }
    }
    for (int64_t v = 0; v < n_vars; ++v) {
        out[v] = -(out[v] + rd[v]);
    }
    for (int64_t f = 0; f < n_fixed; ++f) {
        out[fixed[f]] = 0.0;
    }
}

/* out = the windows' vectors local (n, width) summed into a zeroed vector of n_vars entries,
 * as WindowStructure.scatter sums them (c = 0 .. width - 1, then the nodes). */
void optgait_window_scatter(int64_t n, int64_t nb, int64_t width, const double *local,
                            int64_t n_vars, double *out) {
    for (int64_t v = 0; v < n_vars; ++v) {
        out[v] = 0.0;
    }
    for (int64_t c = 0; c < width; ++c) {
        for (int64_t j = 0; j < n; ++j) {
            out[c + j * nb] += local[j * width + c];
        }
    }
}
