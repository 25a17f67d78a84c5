/* The compiled kernels of optgait's banded interior point (optgait.nlp.kernels).
 *
 * Symmetric banded LDL^T without pivoting. Storage: column j of the lower band of the n x n matrix M is a[j (k + 1) .. j (k + 1) + k],
 * a[j (k + 1) + d] = M[j + d, j] for d = 0 .. k (entries past the last row unused). The
 * factorisation overwrites it in place: a[j (k + 1)] = D[j], a[j (k + 1) + d] = L[j + d, j].
 */
#include <math.h>

/* Factorises M = L D L^T. Returns 0, or j + 1 when the pivot D[j] is zero or not finite (the
 * factorisation stops there). *negative: the number of negative pivots, which is the number
 * of negative eigenvalues of M (Sylvester's law of inertia). */
long optgait_band_ldlt(long n, long k, double *a, long *negative) {
    long neg = 0;
    for (long j = 0; j < n; ++j) {
        double *col = a + j * (k + 1);
        double pivot = col[0];
        if (pivot == 0.0 || !isfinite(pivot)) {
            *negative = neg;
            return j + 1;
        }
        if (pivot < 0.0) {
            ++neg;
        }
        long m = n - 1 - j < k ? n - 1 - j : k;
        double inverse = 1.0 / pivot;
        /* The trailing block loses col col^T / pivot: column j + i, rows j + i .. j + m. */
        for (long i = 1; i <= m; ++i) {
            double factor = col[i] * inverse;
            double *target = a + (j + i) * (k + 1) - i; /* target[t] = M[j + t, j + i] */
            for (long t = i; t <= m; ++t) {
                target[t] -= factor * col[t];
            }
        }
        for (long i = 1; i <= m; ++i) {
            col[i] *= inverse;
        }
    }
    *negative = neg;
    return 0;
}

/* Solves M x = b for r right-hand sides in place; b holds them one after the other
 * (b[c n + i] = entry i of right-hand side c). */
void optgait_band_ldlt_solve(long n, long k, const double *a, long r, double *b) {
    for (long c = 0; c < r; ++c) {
        double *x = b + c * n;
        for (long j = 0; j < n; ++j) { /* L z = b, by columns of L */
            const double *col = a + j * (k + 1);
            long m = n - 1 - j < k ? n - 1 - j : k;
            double xj = x[j];
            for (long i = 1; i <= m; ++i) {
                x[j + i] -= col[i] * xj;
            }
        }
        for (long j = 0; j < n; ++j) {
            x[j] /= a[j * (k + 1)];
        }
        for (long j = n - 1; j >= 0; --j) { /* L^T x = z, a dot product per row of L^T */
            const double *col = a + j * (k + 1);
            long m = n - 1 - j < k ? n - 1 - j : k;
            double sum = x[j];
            for (long i = 1; i <= m; ++i) {
                sum -= col[i] * x[j + i];
            }
            x[j] = sum;
        }
    }
}

/* Adds per-node values into the band: for node j = 0 .. n_nodes - 1 and pair e,
 * a[(pairs[3e] + j step) (k + 1) + pairs[3e + 1]] += values[j stride + pairs[3e + 2]],
 * i.e. entry (column + distance, column) of the matrix, the column moving by step per node. */
void optgait_band_add(long n_nodes, long step, long k, long n_pairs, const long *pairs,
                      long stride, const double *values, double *a) {
    for (long j = 0; j < n_nodes; ++j) {
        const double *v = values + j * stride;
        double *node = a + j * step * (k + 1);
        for (long e = 0; e < n_pairs; ++e) {
            node[pairs[3 * e] * (k + 1) + pairs[3 * e + 1]] += v[pairs[3 * e + 2]];
        }
    }
}

/* M <- diag(scale) M diag(scale) in the band. */
void optgait_band_scale(long n, long k, double *a, const double *scale) {
    for (long j = 0; j < n; ++j) {
        double *col = a + j * (k + 1);
        long m = n - 1 - j < k ? n - 1 - j : k;
        for (long d = 0; d <= m; ++d) {
            col[d] *= scale[j] * scale[j + d];
        }
    }
}

