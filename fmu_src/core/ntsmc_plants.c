/* ntsmc plants beyond the arm: the one-joint servo and the n-link planar chain.
 * Derivations: docs/equations.md. The evaluation order of every expression is
 * the Python oracle's (ntsmc/plants/), so that the plant FMUs reproduce it bit
 * for bit; do not reorder a sum without changing the oracle the same way. */
#include "ntsmc_plants.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ntsmc_linalg.h"

#define NMAX NTSMC_PLANT_N_MAX
#if NTSMC_PLANT_N_MAX > NTSMC_LA_NMAX
#error "ntsmc_linalg.h solves at most NTSMC_LA_NMAX links"
#endif

static void clear_msg(char *msg, size_t len)
{
    if (msg != NULL && len > 0) msg[0] = '\0';
}

/* The shortest of %.15g / %.17g that reads back as v, so 9.81 prints as 9.81. */
static void format_value(char *buf, size_t len, double v)
{
    snprintf(buf, len, "%.15g", v);
    if (isfinite(v) && strtod(buf, NULL) != v) snprintf(buf, len, "%.17g", v);
}

/* 0 if v is finite and > 0 (positive) or >= 0; else the registry's message and -1. index >= 1: name[index]. */
static int check(const char *name, int index, double v, int positive, char *msg, size_t len)
{
    char val[32];
    if (isfinite(v) && (positive ? v > 0.0 : v >= 0.0)) return 0;
    if (msg == NULL || len == 0) return -1;
    format_value(val, sizeof val, v);
    if (index >= 1)
        snprintf(msg, len, "%s[%d] = %s is invalid: %s must be finite and %s 0", name, index, val, name,
                 positive ? ">" : ">=");
    else
        snprintf(msg, len, "%s = %s is invalid: %s must be finite and %s 0", name, val, name, positive ? ">" : ">=");
    return -1;
}

/* ---- one-joint servo ------------------------------------------------------ */

void ntsmc_servo_params_default(ntsmc_servo_params *p)
{
    p->J_m = 1e-5;
    p->N = 20.0;
    p->J_l = 0.01;
    p->b = 0.02;
    p->tau_c = 0.05;
    p->v_s = 0.05;
    p->m_l = 0.2;
    p->r = 0.1;
    p->g = 9.81;
}

int ntsmc_servo_params_check(const ntsmc_servo_params *p, char *msg, size_t len)
{
    clear_msg(msg, len);
    if (check("J_m", 0, p->J_m, 1, msg, len)) return -1;
    if (check("N", 0, p->N, 1, msg, len)) return -1;
    if (check("J_l", 0, p->J_l, 1, msg, len)) return -1;
    if (check("b", 0, p->b, 0, msg, len)) return -1;
    if (check("tau_c", 0, p->tau_c, 0, msg, len)) return -1;
    if (check("v_s", 0, p->v_s, 1, msg, len)) return -1;
    if (check("m_l", 0, p->m_l, 0, msg, len)) return -1;
    if (check("r", 0, p->r, 0, msg, len)) return -1;
    if (check("g", 0, p->g, 0, msg, len)) return -1;
    return 0;
}

static double servo_inertia(const ntsmc_servo_params *p)
{
    return p->J_l + (p->N * p->N) * p->J_m;
}

void ntsmc_servo_nominal(const ntsmc_servo_params *p, double q, double qdot, double *M0, double *h0)
{
    *M0 = servo_inertia(p) / p->N;
    *h0 = (p->b * qdot + p->m_l * p->g * p->r * sin(q)) / p->N;
}

double ntsmc_servo_accel(const ntsmc_servo_params *p, int coulomb, double q, double qdot, double tau)
{
    double rhs = p->N * tau - p->b * qdot;
    if (coulomb) rhs = rhs - p->tau_c * tanh(qdot / p->v_s);
    rhs = rhs - p->m_l * p->g * p->r * sin(q);
    return rhs / servo_inertia(p);
}

void ntsmc_servo_rk4(const ntsmc_servo_params *p, int coulomb, double Ts, int n_sub, double tau, double x[2])
{
    const double h = Ts / n_sub;
    int j;
    for (j = 0; j < n_sub; j++) {
        const double k1q = x[1], k1v = ntsmc_servo_accel(p, coulomb, x[0], x[1], tau);
        const double k2q = x[1] + 0.5 * h * k1v;
        const double k2v = ntsmc_servo_accel(p, coulomb, x[0] + 0.5 * h * k1q, k2q, tau);
        const double k3q = x[1] + 0.5 * h * k2v;
        const double k3v = ntsmc_servo_accel(p, coulomb, x[0] + 0.5 * h * k2q, k3q, tau);
        const double k4q = x[1] + h * k3v;
        const double k4v = ntsmc_servo_accel(p, coulomb, x[0] + h * k3q, k4q, tau);
        x[0] = x[0] + h / 6.0 * (k1q + 2.0 * k2q + 2.0 * k3q + k4q);
        x[1] = x[1] + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
    }
}

/* ---- n-link planar chain -------------------------------------------------- */

void ntsmc_chain_params_default(ntsmc_chain_params *p, int n)
{
    int i;
    p->n = n;
    for (i = 0; i < NMAX; i++) {
        p->m[i] = 1.0;
        p->l[i] = 1.0;
        p->b[i] = 0.1;
    }
    p->g = 9.81;
}

int ntsmc_chain_params_check(const ntsmc_chain_params *p, char *msg, size_t len)
{
    int i;
    clear_msg(msg, len);
    if (p->n < 1 || p->n > NMAX) {
        if (msg != NULL && len > 0) snprintf(msg, len, "n = %d is invalid: the chain has 1 to %d links", p->n, NMAX);
        return -1;
    }
    for (i = 0; i < p->n; i++)
        if (check("m", i + 1, p->m[i], 1, msg, len)) return -1;
    for (i = 0; i < p->n; i++)
        if (check("l", i + 1, p->l[i], 1, msg, len)) return -1;
    if (check("g", 0, p->g, 0, msg, len)) return -1;
    for (i = 0; i < p->n; i++)
        if (check("b", i + 1, p->b[i], 0, msg, len)) return -1;
    return 0;
}

void ntsmc_chain_terms(const ntsmc_chain_params *p, const double *q, const double *qdot, double *M, double *C,
                       double *G)
{
    const int n = p->n;
    double c[NMAX], s[NMAX], w[NMAX], mu[NMAX], cabs[NMAX];
    double D[NMAX][NMAX], R[NMAX][NMAX];
    double th = 0.0, om = 0.0, acc, acc_g;
    int j, k, a, b;
    /* absolute angles and rates, accumulated joint by joint */
    for (j = 0; j < n; j++) {
        th = th + q[j];
        om = om + qdot[j];
        c[j] = cos(th);
        s[j] = sin(th);
        w[j] = om;
    }
    /* mu_j = m_j + ... + m_n, summed from the tip */
    acc = 0.0;
    for (j = n - 1; j >= 0; j--) {
        acc = acc + p->m[j];
        mu[j] = acc;
    }
    /* D_jk = a_jk cos(th_j - th_k) (upper triangle, mirrored), c_j = sum_k a_jk sin(th_j - th_k) w_k^2 */
    for (j = 0; j < n; j++) {
        acc = 0.0;
        for (k = 0; k < n; k++) {
            const double ajk = mu[j > k ? j : k] * p->l[j] * p->l[k];
            if (k >= j) {
                D[j][k] = ajk * (c[j] * c[k] + s[j] * s[k]);
                D[k][j] = D[j][k];
            }
            acc = acc + ajk * (s[j] * c[k] - c[j] * s[k]) * (w[k] * w[k]);
        }
        cabs[j] = acc;
    }
    /* M = S^T D S: R[j][b] = sum_{k >= b} D[j][k], M[a][b] = sum_{j >= a} R[j][b] (a <= b, mirrored) */
    for (j = 0; j < n; j++) {
        acc = 0.0;
        for (k = n - 1; k >= 0; k--) {
            acc = acc + D[j][k];
            R[j][k] = acc;
        }
    }
    for (b = 0; b < n; b++) {
        acc = 0.0;
        for (a = n - 1; a >= 0; a--) {
            acc = acc + R[a][b];
            if (a <= b) {
                M[a * n + b] = acc;
                M[b * n + a] = acc;
            }
        }
    }
    /* C = S^T c, G = S^T g: suffix sums */
    acc = 0.0;
    acc_g = 0.0;
    for (a = n - 1; a >= 0; a--) {
        acc = acc + cabs[a];
        acc_g = acc_g + p->g * mu[a] * p->l[a] * c[a];
        C[a] = acc;
        G[a] = acc_g;
    }
}

int ntsmc_chain_accel(const ntsmc_chain_params *p, int friction, const double *q, const double *qdot,
                      const double *tau, double *qddot)
{
    double M[NMAX * NMAX], C[NMAX], G[NMAX], rhs[NMAX];
    int i, bi, bj;
    if (p->n < 1 || p->n > NMAX) return -1;
    ntsmc_chain_terms(p, q, qdot, M, C, G);
    for (i = 0; i < p->n; i++) {
        double r = tau[i] - C[i] - G[i];
        if (friction) r = r - p->b[i] * qdot[i];
        rhs[i] = r;
    }
    /* M of a chain with positive masses and lengths is symmetric positive definite at every finite state:
     * a refusal is a state no longer finite */
    return ntsmc_la_spd_solve(p->n, M, rhs, qddot, &bi, &bj) == NTSMC_LA_OK ? 0 : -1;
}

int ntsmc_chain_rk4(const ntsmc_chain_params *p, int friction, double Ts, int n_sub, const double *tau, double *x)
{
    const int n = p->n;
    const double h = Ts / n_sub;
    double k1[NMAX], k2[NMAX], k3[NMAX], k4[NMAX]; /* accelerations of the four stages */
    double v2[NMAX], v3[NMAX], v4[NMAX];           /* velocities of stages 2-4 (stage 1: x's own) */
    double qs[NMAX];
    int j, i;
    for (j = 0; j < n_sub; j++) {
        const double *q = x, *v = x + n;
        if (ntsmc_chain_accel(p, friction, q, v, tau, k1)) return -1;
        for (i = 0; i < n; i++) {
            qs[i] = q[i] + 0.5 * h * v[i];
            v2[i] = v[i] + 0.5 * h * k1[i];
        }
        if (ntsmc_chain_accel(p, friction, qs, v2, tau, k2)) return -1;
        for (i = 0; i < n; i++) {
            qs[i] = q[i] + 0.5 * h * v2[i];
            v3[i] = v[i] + 0.5 * h * k2[i];
        }
        if (ntsmc_chain_accel(p, friction, qs, v3, tau, k3)) return -1;
        for (i = 0; i < n; i++) {
            qs[i] = q[i] + h * v3[i];
            v4[i] = v[i] + h * k3[i];
        }
        if (ntsmc_chain_accel(p, friction, qs, v4, tau, k4)) return -1;
        for (i = 0; i < n; i++) {
            x[i] = q[i] + h / 6.0 * (v[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
        }
        for (i = 0; i < n; i++) {
            x[n + i] = x[n + i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
    return 0;
}
