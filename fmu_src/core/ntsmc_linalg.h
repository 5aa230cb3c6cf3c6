/* ntsmc linear algebra, in plain C99: the one n x n solver of the C sources, shared by the
 * core's laws (ntsmc_core.c), the plants (ntsmc_plants.c) and the controller FMU's delay
 * predictor (Controller/model.c). Static inline functions, so every FMU and the core library
 * compile their own copy without another source file; no allocation, no globals, no I/O
 * beyond snprintf into the caller's buffer. Matrices are row-major n x n, 1 <= n <=
 * NTSMC_LA_NMAX.
 *
 * One rule decides whether an inertia M (the nominal M0 of the laws, the plant's M) can be
 * solved with, at every n: every entry finite, M_ij and M_ji within NTSMC_LA_SYM_TOL max|M|
 * (symmetric), and every Cholesky pivot above NTSMC_LA_PIVOT_TOL M_jj and above zero
 * (positive definite, not singular to working precision). The Python oracle (ntsmc/linalg.py)
 * applies the same rule with the same operations in the same order, so the two agree bit for
 * bit and refuse with the same message. */
#ifndef NTSMC_LINALG_H
#define NTSMC_LINALG_H

#include <math.h>
#include <stddef.h>
#include <stdio.h>

/* the largest n (the laws' NTSMC_NMAX and the chain's NTSMC_PLANT_N_MAX are both 8) */
#define NTSMC_LA_NMAX 8

/* Relative tolerances of the rule: an entry pair M_ij, M_ji differing by more than
 * NTSMC_LA_SYM_TOL max|M| is not symmetric (a model assembled in a different order may differ
 * by a few ulp, a model error by much more); a pivot at or below NTSMC_LA_PIVOT_TOL M_jj is
 * a singular or indefinite M (a condition number near 1e14, where a solve keeps no digit). */
#define NTSMC_LA_SYM_TOL 1e-12
#define NTSMC_LA_PIVOT_TOL 1e-14

/* Why M is refused (0: accepted) */
#define NTSMC_LA_OK 0
#define NTSMC_LA_NOT_FINITE 1 /* an entry is NaN or infinite */
#define NTSMC_LA_NOT_SYMMETRIC 2
#define NTSMC_LA_NOT_POSITIVE 3 /* a pivot <= NTSMC_LA_PIVOT_TOL M_jj or <= 0: singular or indefinite */

/* det M = M11 M22 - M12 M21 of a 2 x 2 M, as ntsmc_la_solve2 forms it. */
static inline double ntsmc_la_det2(const double M[4])
{
    return M[0] * M[3] - M[1] * M[2];
}

/* x = M^{-1} b for a 2 x 2 M by Cramer's rule with det = ntsmc_la_det2(M), which the caller has
 * checked (ntsmc_la_solve2's arithmetic once det is accepted). */
static inline void ntsmc_la_cramer2(const double M[4], const double b[2], double det, double x[2])
{
    x[0] = (M[3] * b[0] - M[1] * b[1]) / det;
    x[1] = (M[0] * b[1] - M[2] * b[0]) / det;
}

/* x = M^{-1} b for a 2 x 2 M by its explicit inverse (Cramer's rule), the two-joint arm's fast
 * path; -1 (x untouched) if det M is zero or not finite. */
static inline int ntsmc_la_solve2(const double M[4], const double b[2], double x[2])
{
    const double det = ntsmc_la_det2(M);
    if (det == 0.0 || !isfinite(det)) return -1;
    ntsmc_la_cramer2(M, b, det, x);
    return 0;
}

/* M^{-1} of a 2 x 2 M by its adjugate (det M nonzero: the caller has accepted M). */
static inline void ntsmc_la_inverse2(const double M[4], double Minv[4])
{
    const double det = M[0] * M[3] - M[1] * M[2];
    Minv[0] = M[3] / det;
    Minv[1] = -M[1] / det;
    Minv[2] = -M[2] / det;
    Minv[3] = M[0] / det;
}

/* The Cholesky factor L (lower, row-major n x n: the strict upper triangle is not written) of
 * M = L L^T, from M's lower triangle, after the rule's checks; NTSMC_LA_OK, or why not with
 * (*bi, *bj) the offending entry (0-based; for a pivot, bi = bj = its index). */
static inline int ntsmc_la_cholesky(int n, const double M[], double L[], int *bi, int *bj)
{
    double scale = 0.0;
    int i, j, k;
    for (i = 0; i < n * n; i++) {
        if (!isfinite(M[i])) {
            *bi = i / n;
            *bj = i % n;
            return NTSMC_LA_NOT_FINITE;
        }
        if (fabs(M[i]) > scale) scale = fabs(M[i]);
    }
    for (i = 0; i < n; i++)
        for (j = 0; j < i; j++)
            if (fabs(M[i * n + j] - M[j * n + i]) > NTSMC_LA_SYM_TOL * scale) {
                *bi = i;
                *bj = j;
                return NTSMC_LA_NOT_SYMMETRIC;
            }
    for (j = 0; j < n; j++) {
        double d = M[j * n + j];
        for (k = 0; k < j; k++) d = d - L[j * n + k] * L[j * n + k];
        if (!(d > NTSMC_LA_PIVOT_TOL * fabs(M[j * n + j])) || !(d > 0.0)) {
            *bi = *bj = j;
            return NTSMC_LA_NOT_POSITIVE;
        }
        L[j * n + j] = sqrt(d);
        for (i = j + 1; i < n; i++) {
            double v = M[i * n + j];
            for (k = 0; k < j; k++) v = v - L[i * n + k] * L[j * n + k];
            L[i * n + j] = v / L[j * n + j];
        }
    }
    return NTSMC_LA_OK;
}

/* x = M^{-1} b from the Cholesky factor L of M: L y = b forward, then L^T x = y backward, each
 * sum left to right (x may be b). */
static inline void ntsmc_la_cholesky_solve(int n, const double L[], const double b[], double x[])
{
    int i, k;
    for (i = 0; i < n; i++) {
        double v = b[i];
        for (k = 0; k < i; k++) v = v - L[i * n + k] * x[k];
        x[i] = v / L[i * n + i];
    }
    for (i = n - 1; i >= 0; i--) {
        double v = x[i];
        for (k = i + 1; k < n; k++) v = v - L[k * n + i] * x[k];
        x[i] = v / L[i * n + i];
    }
}

/* M^{-1} (row-major) from the Cholesky factor L of M, column j solving M x = e_j. */
static inline void ntsmc_la_cholesky_inverse(int n, const double L[], double Minv[])
{
    double col[NTSMC_LA_NMAX];
    int i, j;
    for (j = 0; j < n; j++) {
        for (i = 0; i < n; i++) col[i] = i == j ? 1.0 : 0.0;
        ntsmc_la_cholesky_solve(n, L, col, col);
        for (i = 0; i < n; i++) Minv[i * n + j] = col[i];
    }
}

/* x = M^{-1} b by the Cholesky factorisation at every n; the rule's NTSMC_LA_OK, or why not
 * (x untouched). */
static inline int ntsmc_la_spd_solve(int n, const double M[], const double b[], double x[], int *bi, int *bj)
{
    double L[NTSMC_LA_NMAX * NTSMC_LA_NMAX];
    const int why = ntsmc_la_cholesky(n, M, L, bi, bj);
    if (why != NTSMC_LA_OK) return why;
    ntsmc_la_cholesky_solve(n, L, b, x);
    return NTSMC_LA_OK;
}

/* x = M0^{-1} b as the laws form it: the rule's checks at every n (the factor of a 2 x 2 M0 is
 * computed and dropped), then n = 2 by the explicit 2 x 2 inverse (the arm's arithmetic, which
 * the two-joint results are pinned to) and any other n from the Cholesky factor. */
static inline int ntsmc_la_nominal_solve(int n, const double M0[], const double b[], double x[], int *bi, int *bj)
{
    double L[NTSMC_LA_NMAX * NTSMC_LA_NMAX];
    const int why = ntsmc_la_cholesky(n, M0, L, bi, bj);
    if (why != NTSMC_LA_OK) return why;
    if (n == 2) {
        if (ntsmc_la_solve2(M0, b, x) != 0) { /* unreachable: accepted pivots give det > 0 */
            *bi = *bj = 1;
            return NTSMC_LA_NOT_POSITIVE;
        }
        return NTSMC_LA_OK;
    }
    ntsmc_la_cholesky_solve(n, L, b, x);
    return NTSMC_LA_OK;
}

/* M0^{-1} of an M0 that ntsmc_la_nominal_solve accepted: n = 2 by the adjugate, other n from the
 * Cholesky factor; NTSMC_LA_OK, or (for an M0 the rule refuses, Minv untouched) why not, so that no
 * path reads a factor that was not written. */
static inline int ntsmc_la_nominal_inverse(int n, const double M0[], double Minv[])
{
    if (n == 2) {
        ntsmc_la_inverse2(M0, Minv);
    } else {
        double L[NTSMC_LA_NMAX * NTSMC_LA_NMAX];
        int bi, bj;
        const int why = ntsmc_la_cholesky(n, M0, L, &bi, &bj);
        if (why != NTSMC_LA_OK) return why;
        ntsmc_la_cholesky_inverse(n, L, Minv);
    }
    return NTSMC_LA_OK;
}

/* The reason for a refusal `why` of ntsmc_la_cholesky at (bi, bj) into msg (at most len bytes,
 * NUL-terminated), naming the matrix as `what` (e.g. "the nominal inertia") and `sym` ("M0"). */
static inline void ntsmc_la_message(int n, const double M[], int why, int bi, int bj, const char *what,
                                    const char *sym, char *msg, size_t len)
{
    if (msg == NULL || len == 0) return;
    if (why == NTSMC_LA_NOT_FINITE)
        snprintf(msg, len, "%s %s[%d,%d] = %g is not finite", what, sym, bi + 1, bj + 1, M[bi * n + bj]);
    else if (why == NTSMC_LA_NOT_SYMMETRIC)
        snprintf(msg, len, "%s %s (%d x %d) is not symmetric: %s[%d,%d] = %.17g but %s[%d,%d] = %.17g; %s must be "
                 "symmetric positive definite", what, sym, n, n, sym, bi + 1, bj + 1, M[bi * n + bj], sym, bj + 1,
                 bi + 1, M[bj * n + bi], sym);
    else if (why == NTSMC_LA_NOT_POSITIVE)
        snprintf(msg, len, "%s %s (%d x %d) is singular or not positive definite (Cholesky pivot %d <= %g %s[%d,%d]); "
                 "%s must be symmetric positive definite", what, sym, n, n, bi + 1, NTSMC_LA_PIVOT_TOL, sym, bi + 1,
                 bi + 1, sym);
    else
        msg[0] = '\0';
}

#endif
