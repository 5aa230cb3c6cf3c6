/* ntsmc plants beyond the arm, in plain C99: the one-joint servo (motor, gear,
 * load) and the n-link planar chain. No FMI types, no I/O, no allocation, no
 * globals. Equations: docs/equations.md ("One-joint servo", "n-link planar
 * chain"). Every expression is evaluated in the order of the Python oracle
 * (ntsmc/plants/servo.py, ntsmc/plants/chain.py), so the two agree bit for bit.
 * Independent of ntsmc_core.h: the chain's length is its own run-time n. */
#ifndef NTSMC_PLANTS_H
#define NTSMC_PLANTS_H

#include <stddef.h>

#define NTSMC_PLANT_N_MAX 8 /* the longest chain (ntsmc.registry.N_MAX_PLANT) */

/* ---- one-joint servo ------------------------------------------------------ */
typedef struct {
    double J_m;   /* kg m^2, rotor inertia */
    double N;     /* gear ratio, motor turns per load turn */
    double J_l;   /* kg m^2, load inertia */
    double b;     /* N m s/rad, viscous friction at the load */
    double tau_c; /* N m, Coulomb friction at the load (smoothed: tanh(qdot / v_s)) */
    double v_s;   /* rad/s */
    double m_l;   /* kg, point mass of the load */
    double r;     /* m, its radius (q = 0 hangs down) */
    double g;     /* m/s^2 */
} ntsmc_servo_params;

void ntsmc_servo_params_default(ntsmc_servo_params *p);
/* 0 if valid; else -1 and "name = value is invalid: name must be ..." in msg. */
int ntsmc_servo_params_check(const ntsmc_servo_params *p, char *msg, size_t len);
/* Nominal model M0 qddot + h0 = tau: M0 = J / N, h0 = (b qdot + m_l g r sin q) / N. */
void ntsmc_servo_nominal(const ntsmc_servo_params *p, double q, double qdot, double *M0, double *h0);
/* qddot of the true servo; coulomb = 0 drops the Coulomb friction. */
double ntsmc_servo_accel(const ntsmc_servo_params *p, int coulomb, double q, double qdot, double tau);
/* n_sub classic RK4 steps of Ts / n_sub with tau held; x = (q, qdot). */
void ntsmc_servo_rk4(const ntsmc_servo_params *p, int coulomb, double Ts, int n_sub, double tau, double x[2]);

/* ---- n-link planar chain -------------------------------------------------- */
typedef struct {
    int n;                         /* links, 1 <= n <= NTSMC_PLANT_N_MAX */
    double m[NTSMC_PLANT_N_MAX];   /* kg, point mass at the end of link i */
    double l[NTSMC_PLANT_N_MAX];   /* m, length of link i */
    double b[NTSMC_PLANT_N_MAX];   /* N m s/rad, viscous friction of joint i */
    double g;                      /* m/s^2 */
} ntsmc_chain_params;

void ntsmc_chain_params_default(ntsmc_chain_params *p, int n); /* m = l = 1, b = 0.1, g = 9.81 */
int ntsmc_chain_params_check(const ntsmc_chain_params *p, char *msg, size_t len);
/* M (n x n, row-major), the Coriolis and centrifugal vector C and gravity G at (q, qdot). */
void ntsmc_chain_terms(const ntsmc_chain_params *p, const double *q, const double *qdot, double *M, double *C,
                       double *G);
/* qddot = M^-1 (tau - C - G - friction b qdot) by the Cholesky solve of ntsmc_linalg.h; 0, or -1
 * (qddot untouched) if M is refused by its rule (not finite, not symmetric, not positive definite). */
int ntsmc_chain_accel(const ntsmc_chain_params *p, int friction, const double *q, const double *qdot,
                      const double *tau, double *qddot);
/* n_sub RK4 steps of Ts / n_sub with tau held; x = (q[0..n-1], qdot[0..n-1]). 0, or -1 (x
 * partly advanced: the caller keeps its own copy) if a stage's M is not positive definite. */
int ntsmc_chain_rk4(const ntsmc_chain_params *p, int friction, double Ts, int n_sub, const double *tau, double *x);

#endif
