/* ntsmc C core: the control laws of Tran & Kang (2015) and the two-link arm
 * (47)-(49), in plain C99. No FMI types, no I/O, no allocation, no globals.
 * Equations and sign conventions: docs/equations.md. Equation numbers are the
 * paper's. The laws take a run-time joint count n, 1 <= n <= NTSMC_NMAX: their
 * vectors are double[n] (arrays of NTSMC_NMAX in the structs), matrices n x n
 * row-major. The arm (47)-(49) and the closed loop are the n = NTSMC_N = 2 case. */
#ifndef NTSMC_CORE_H
#define NTSMC_CORE_H

#include <stddef.h>

#include "ntsmc_actuator.h"

/* the largest joint count of the laws (a compile-time bound: no allocation) */
#define NTSMC_NMAX 8
/* the joint count of the two-link arm (47)-(49) */
#define NTSMC_N 2

typedef enum {
    NTSMC_LAW_ST_NTSMC = 0,    /* (28)-(30), z convention of (32) */
    NTSMC_LAW_NTSMC_SIGN = 1,  /* (20), sign(s) */
    NTSMC_LAW_NTSMC_SAT = 2,   /* (20), sat(s / boundary_layer) */
    NTSMC_LAW_NTSMC_SMOOTH = 3,/* (20), s / (||s||_2 + boundary_layer) (Remark 8) */
    NTSMC_LAW_C_TSMC = 4       /* (52), Yu et al. */
} ntsmc_law;

typedef struct {
    double m1, m2, l1, l2, g;  /* kg, kg, m, m, m/s^2 */
} ntsmc_arm_params;

/* The gains of ntsmc_law_params after law and n, in the struct's order, which is that of
 * ntsmc.registry.GAINS: J(name, inf) a per-joint double[NTSMC_NMAX], D(name, inf) a double (inf: 1 if
 * +INF is a value, a limit that is off), I(name, lo, hi) an int code lo..hi (a choice). The struct, the
 * FMU state's field table and the layout the ctypes binding is checked against (ntsmc_layout.c) are
 * made from this one list. */
#define NTSMC_LAW_GAINS(J, D, I)                                                                               \
    /* surface (3) */                                                                                          \
    J(beta1, 0) J(beta2, 0) D(alpha, 0) D(lambda, 0) D(eps_guard, 0)                                           \
    /* ST-NTSMC (30) */                                                                                        \
    J(k1, 0) J(k2, 0)                                                                                          \
    /* NTSMC (20) */                                                                                           \
    J(eta, 0) D(boundary_layer, 0)                                                                             \
    /* C-TSMC (52) */                                                                                          \
    J(beta, 0) J(eta1, 0) J(eta2, 0) D(gamma, 0) D(phi, 0)                                                     \
    /* actuator (ntsmc_actuator.h): limit (N.m, > 0, +inf none), ntsmc_anti_windup, ntsmc_discretisation */    \
    J(tau_max, 1) I(anti_windup, NTSMC_AW_NONE, NTSMC_AW_CONDITIONED)                                          \
    I(discretisation, NTSMC_DISC_EXPLICIT, NTSMC_DISC_IMPLICIT)

#define NTSMC_GAIN_J_(name, inf) double name[NTSMC_NMAX];
#define NTSMC_GAIN_D_(name, inf) double name;
#define NTSMC_GAIN_I_(name, lo, hi) int name;
typedef struct {
    ntsmc_law law;
    int n; /* joint count, 1..NTSMC_NMAX; the per-joint arrays are read up to n */
    NTSMC_LAW_GAINS(NTSMC_GAIN_J_, NTSMC_GAIN_D_, NTSMC_GAIN_I_)
} ntsmc_law_params;

#include "ntsmc_contracts.h" /* ACSL only: the preconditions of the run-time-error proof */

/* The unknown terms (49) of the true plant, switchable and scalable:
 * F = friction_scale [qdot1 + 2 sin q1, 0.5 sin q2],
 * tau_d = disturbance_amplitude [sin(w t), cos(2 w t)], w = disturbance_frequency.
 * The defaults (1, 0.2 N.m, 1 rad/s) are (49) as printed. */
typedef struct {
    int friction, disturbance;           /* on (1) / off (0) */
    double friction_scale;               /* >= 0 */
    double disturbance_amplitude;        /* N.m, >= 0 */
    double disturbance_frequency;        /* rad/s, > 0 */
} ntsmc_terms49;

/* Reference (50) generalised: q_d,i = offset_i + amplitude_i sin(omega t + phase_i),
 * i = 1..n. */
typedef struct {
    int n; /* joint count, 1..NTSMC_NMAX */
    double offset[NTSMC_NMAX], amplitude[NTSMC_NMAX], omega, phase[NTSMC_NMAX];
} ntsmc_reference;

/* Table 1 defaults (ST-NTSMC row, C-TSMC row) plus ntsmc's NTSMC defaults, n = 2,
 * every one of the NTSMC_NMAX per-joint entries set. */
void ntsmc_law_params_default(ntsmc_law_params *p);
void ntsmc_arm_params_default(ntsmc_arm_params *a);   /* m = l = 1, g = 9.81 */
void ntsmc_reference_default(ntsmc_reference *r);     /* (50), n = 2 (joints 3.. as joint 1) */
void ntsmc_terms49_default(ntsmc_terms49 *e);         /* (49) as printed, both on */

/* Validates p; returns 0 if valid, else writes the parameter's name and its
 * allowed range into msg (NUL-terminated, at most len bytes) and returns -1. */
int ntsmc_law_params_check(const ntsmc_law_params *p, char *msg, size_t len);
int ntsmc_arm_params_check(const ntsmc_arm_params *a, char *msg, size_t len);
int ntsmc_terms49_check(const ntsmc_terms49 *e, char *msg, size_t len);

/* Reference value, velocity and acceleration at t (r->n entries each). */
void ntsmc_reference_eval(const ntsmc_reference *r, double t, double qd[], double qd_dot[], double qd_ddot[]);

/* Surface (3) and A (21) over the p->n joints (r = eps^T eps summed over all n),
 * with the eps_guard rule of docs/equations.md. */
void ntsmc_surface(const ntsmc_law_params *p, double t, const double eps[], const double deps[], double s[],
                   double A[]);

/* Arm dynamics (48): M (row-major 2x2), C (vector C(q, qdot)), G. */
void ntsmc_arm_terms(const ntsmc_arm_params *a, const double q[NTSMC_N], const double qdot[NTSMC_N],
                     double M[NTSMC_N * NTSMC_N], double C[NTSMC_N], double G[NTSMC_N]);

/* Control law for the model M0 qddot + h0 = tau of n = p->n joints, nominal terms
 * M0 (n x n, row-major), h0 = C0 + G0: f = -M0^{-1} h0, b = M0^{-1}. z is the ST
 * integral state (ignored by other laws). Writes u (torque), s (the law's own
 * surface: (3) for (20)/(28), Yu's s for (52)); every vector has n entries.
 * M0 must be symmetric positive definite at every n, by the one rule of ntsmc_linalg.h
 * (symmetric within a tolerance, Cholesky pivots above one); M0^{-1} h0 is then the
 * explicit 2 x 2 inverse for n = 2 and the Cholesky solve for any other n.
 * Returns 0, or -1 if M0 is refused (u is then zero, s is written): see
 * ntsmc_nominal_check for the reason. */
int ntsmc_control(const ntsmc_law_params *p, double t,
                  const double q[], const double qdot[],
                  const double qd[], const double qd_dot[], const double qd_ddot[],
                  const double M0[], const double h0[],
                  const double z[], double u[], double s[]);

/* Whether ntsmc_control accepts the nominal inertia M0 (n x n, row-major): 0, or -1
 * with the reason in msg (not finite / not symmetric / singular or not positive definite),
 * the same rule and message at every n. */
int ntsmc_nominal_check(int n, const double M0[], char *msg, size_t len);

/* One controller sample with the actuator options (docs/equations.md, "Actuator
 * limits", "Implicit discretisation"): st is the controller state at t_k in the
 * layout of ntsmc_actuator.h (NTSMC_ACT_STATE_LEN(p->n) doubles: z, dhat, spred,
 * primed); Ts the sample time. Writes the applied (saturated) torque u, s, and, if
 * next is not NULL, the state at t_{k+1} (next may alias st). With tau_max = +inf and
 * explicit discretisation, u, s are those of ntsmc_control and next's z that of
 * ntsmc_integral_update, bit for bit. Returns 0, or -1 if M0 is refused. */
/*@ requires ntsmc_registry_ranges(p) && ntsmc_gains_in_box(p);
    requires in_box(Ts, NTSMC_BOX_TS_LO, NTSMC_BOX_TS_HI) && in_box(t, 0.0, NTSMC_BOX_T_HI);
    requires inputs_in_box(q, p->n) && inputs_in_box(qdot, p->n) && inputs_in_box(qd, p->n);
    requires inputs_in_box(qd_dot, p->n) && inputs_in_box(qd_ddot, p->n) && inputs_in_box(h0, p->n);
    requires inertia_in_box(M0, p->n);
    requires inputs_in_box(st, 3 * p->n) && (st[3 * p->n] == 0.0 || st[3 * p->n] == 1.0); */
int ntsmc_control_step(const ntsmc_law_params *p, double Ts, double t,
                       const double q[], const double qdot[],
                       const double qd[], const double qd_dot[], const double qd_ddot[],
                       const double M0[], const double h0[],
                       const double *st, double u[], double s[], double *next);

/* ST integral state update (forward Euler of (30)) over the p->n joints:
 * z <- z - Ts k2 sign(s); the unconditioned explicit update (ntsmc_control_step
 * gives it for every option). */
/*@ requires ntsmc_registry_ranges(p) && ntsmc_gains_in_box(p);
    requires in_box(Ts, NTSMC_BOX_TS_LO, NTSMC_BOX_TS_HI);
    requires \forall integer i; 0 <= i < p->n ==> \is_finite(s[i]);
    requires inputs_in_box(z, p->n); */
void ntsmc_integral_update(const ntsmc_law_params *p, double Ts, const double s[], double z[]);

/* True plant (47): qddot = M^{-1}(tau + tau_d(t) + F(q, qdot) - C - G), with the
 * friction F and the disturbance tau_d of (49) as e says. */
void ntsmc_arm_accel(const ntsmc_arm_params *a, const ntsmc_terms49 *e, double t,
                     const double q[NTSMC_N], const double qdot[NTSMC_N], const double tau[NTSMC_N],
                     double qddot[NTSMC_N]);

/* n_sub classic RK4 steps of size Ts/n_sub with tau held; state x = (q1, q2, qdot1, qdot2). 0, or -1
 * (x untouched) if at a stage det M of (48) is below half its lower bound l1^2 l2^2 m2 m1 (M singular to
 * working precision: never for an arm with 1 + (m2 / m1) (1 + l2 / l1)^2 <= 2.2e14, ntsmc_core.c). The delay
 * predictor's step (the controller FMU, ntsmc/delay.py); ntsmc_arm_rk4_memo is the plant's, unguarded.
 * The run-time-error proof's preconditions are the predictor's call: one step without (49). */
/*@ requires arm_in_box(a) && e->friction == 0 && e->disturbance == 0 && n_sub == 1;
    requires in_box(t, 0.0, NTSMC_BOX_T_HI) && in_box(Ts, NTSMC_BOX_TS_LO, NTSMC_BOX_TS_HI);
    requires inputs_in_box(tau, 2) && inputs_in_box(x, 4); */
int ntsmc_arm_rk4(const ntsmc_arm_params *a, const ntsmc_terms49 *e, double t, double Ts,
                  int n_sub, const double tau[NTSMC_N], double x[2 * NTSMC_N]);

/* The disturbance tau_d of an RK4 call's last stage time, kept for the first stage
 * of the next call when it falls on the same time with the same (49) terms (all
 * compared bit for bit, so a stale memo is never used: it only misses). */
typedef struct {
    int valid;                     /* 0: empty */
    double t, amplitude, frequency; /* the key */
    double d[NTSMC_N];             /* tau_d(t) */
} ntsmc_rk4_memo;

/* ntsmc_arm_rk4 without its guard (a det M that ntsmc_la_solve2 refuses gives NaN), reusing and
 * updating *memo (set memo->valid = 0 before the first call): the same x as ntsmc_arm_rk4 where it
 * accepts, bit for bit, with one tau_d evaluation fewer per call when consecutive calls meet at the
 * same time. */
void ntsmc_arm_rk4_memo(const ntsmc_arm_params *a, const ntsmc_terms49 *e, double t, double Ts,
                        int n_sub, const double tau[NTSMC_N], double x[2 * NTSMC_N], ntsmc_rk4_memo *memo);

/* The layout of a struct the ctypes binding (ntsmc/native.py) mirrors: its size and each field's
 * offset and size, by name, in declaration order (ntsmc_layout.c, in the shared library only). */
typedef struct {
    const char *name;
    size_t offset, size;
} ntsmc_field_layout;
typedef struct {
    const char *name; /* the C type name: "ntsmc_law_params", ... */
    size_t size;
    size_t n_fields;
    const ntsmc_field_layout *fields;
} ntsmc_struct_layout;
/* Every such struct (count of them in *count): the table is static const. */
const ntsmc_struct_layout *ntsmc_struct_layouts(size_t *count);

/* Whole sampled-data closed loop (docs/equations.md, "Sampled-data loop"): n_steps
 * controller steps; every output array has (n_steps + 1) rows of NTSMC_N columns
 * (t: n_steps + 1 values). Row k holds the state at t_k and the u, s, z computed there
 * (row n_steps: computed but not applied). Returns 0, or -1 on a refused M0. */
typedef struct {
    ntsmc_law_params law;
    ntsmc_arm_params plant, nominal;
    ntsmc_terms49 terms;
    ntsmc_reference ref;
    double q0[NTSMC_N], qdot0[NTSMC_N];
    double Ts;
    int n_sub;
} ntsmc_loop_config;

/* Validates a whole loop configuration (law and reference with n = 2: the arm's joint
 * count, plant, nominal, terms, Ts > 0, n_sub >= 1, finite initial state and
 * reference); same contract as ntsmc_law_params_check. */
int ntsmc_loop_config_check(const ntsmc_loop_config *cfg, char *msg, size_t len);

/* Rows 0..n_steps of t, q, qdot, e, edot, s, u, z (N per row but t); t[k] is written once
 * row k is complete. Returns 0; -1 if the law refuses at row k (its nominal M0 no longer
 * invertible: rows before k written, t[k] not); -2 (and writes nothing) if
 * ntsmc_loop_config_check refuses cfg. */
int ntsmc_closed_loop(const ntsmc_loop_config *cfg, size_t n_steps,
                      double *t, double *q, double *qdot, double *e, double *edot,
                      double *s, double *u, double *z);

#endif
