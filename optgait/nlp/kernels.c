/* The compiled kernels of optgait's banded interior point (optgait.nlp.kernels).
 *
 * Symmetric band matrices are stored as their lower band by columns: column j of the n x n
 * matrix M is a[j (k + 1) .. j (k + 1) + k], a[j (k + 1) + d] = M[j + d, j] for d = 0 .. k
 * (entries past the last row unused). The LDL^T factorisation overwrites it in place:
 * a[j (k + 1)] = D[j], a[j (k + 1) + d] = L[j + d, j]. Sizes and indices are 64-bit.
 */
#include <math.h>
#include <stdint.h>

/* Factorises M = L D L^T. Returns 0, or j + 1 when the pivot D[j] is zero or not finite (the
 * factorisation stops there). *negative: the number of negative pivots, which is the number
 * of negative eigenvalues of M (Sylvester's law of inertia). */
int64_t optgait_band_ldlt(int64_t n, int64_t k, double *a, int64_t *negative) {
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
void optgait_band_ldlt_solve(int64_t n, int64_t k, const double *a, int64_t r, double *b) {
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
void optgait_window_jy(int64_t n, int64_t nb, int64_t width, int64_t m, const double *jac_t,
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

/* The steps of the active rows' slacks and multipliers along dy (the interior point's
 * _Newton.steps): row e, at flat index index[e] = j m + i (ascending), changes by
 * dc = sum_a y[j nb + a] jac_t[j, a, i] (a ascending from 0, as optgait_window_jy);
 * ds[e] = dc sign[e] + rp[e], dl[e] = -((lam[e] ds[e] + rc[e]) / s[e]). scratch holds m
 * entries (one node's dc). The caller checks that every index is below n m. */
void optgait_row_steps(int64_t n, int64_t nb, int64_t width, int64_t m, const double *jac_t,
                       const double *y, int64_t n_active, const int64_t *index,
                       const double *sign, const double *rp, const double *lam,
                       const double *s, const double *rc, double *scratch, double *ds,
                       double *dl) {
    int64_t node = -1;
    for (int64_t e = 0; e < n_active; ++e) {
        int64_t j = index[e] / m;
        if (j != node) { /* the node's J y, all its rows at once (vectorised over i) */
            node = j;
            const double *block = jac_t + j * width * m;
            const double *yj = y + j * nb;
            for (int64_t i = 0; i < m; ++i) {
                scratch[i] = 0.0;
            }
            for (int64_t a = 0; a < width; ++a) {
                const double *row = block + a * m;
                double ya = yj[a];
                for (int64_t i = 0; i < m; ++i) {
                    scratch[i] += ya * row[i];
                }
            }
        }
        double d = scratch[index[e] - j * m] * sign[e] + rp[e];
        ds[e] = d;
        dl[e] = -((lam[e] * d + rc[e]) / s[e]);
    }
}
