/* ntsmc actuator: torque limits with a conditioned (anti-windup) integrator and
 * the implicit discretisation of the switching terms of (20) and (30), in
 * plain C99 over n joints (arrays, no globals, no allocation). Derivations and
 * equation labels (S1)-(S4), (I1)-(I6), (P1): docs/equations.md, "Actuator
 * limits" and "Implicit discretisation". The Python oracle is ntsmc/actuator.py.
 *
 * The controller state of the implicit scheme is one array of
 * NTSMC_ACT_STATE_LEN(n) doubles: z[n] (the integral state of (32)), dhat[n]
 * (the perturbation estimate (I5)), spred[n] (the prediction of s at this
 * sample, (I3)) and primed (1 once spred holds a prediction, else 0). */
#ifndef NTSMC_ACTUATOR_H
#define NTSMC_ACTUATOR_H

#define NTSMC_ACT_STATE_LEN(n) (3 * (n) + 1)

typedef enum { NTSMC_AW_NONE = 0, NTSMC_AW_CONDITIONED = 1 } ntsmc_anti_windup;
typedef enum { NTSMC_DISC_EXPLICIT = 0, NTSMC_DISC_IMPLICIT = 1 } ntsmc_discretisation;

/* 1 if some tau_max[i] is finite (a limit is active), else 0. */
int ntsmc_act_limited(int n, const double tau_max[]);

/* (S1) tau[i] = clamp(u[i], -tau_max[i], tau_max[i]); tau may alias u. */
void ntsmc_act_saturate(int n, const double tau_max[], const double u[], double tau[]);

/* (S2) dw = Minv (tau - u), Minv row-major n x n. */
void ntsmc_act_shortfall(int n, const double Minv[], const double tau[], const double u[], double dw[]);

/* (S3) Z[i] = sum_j |Minv[i][j]| tau_max[j] (+inf if some tau_max[j] is +inf). */
void ntsmc_act_z_box(int n, const double Minv[], const double tau_max[], double Z[]);

/* (S4) z[i] <- clamp(z[i] + c_i step[i], -Z[i], Z[i]), c_i = 0 if step[i] dw[i] < 0 else 1. */
void ntsmc_act_conditioned(int n, const double step[], const double dw[], const double Z[], double z[]);

/* (I1)-(I4) the implicit super-twisting step of one joint from the measured s and
 * the integral z: writes the predicted s of the next sample (*shat), the next
 * integral (*zp) and returns nu, the s-acceleration that takes s to *shat in Ts. */
double ntsmc_act_implicit_st(double s, double z, double Ts, double k1, double k2, double *shat, double *zp);

/* (I6') the sampled input gain of the surface (3) under a zero-order hold, per joint:
 * g[i] = 1 + Ts/2 (beta1[i] + beta2[i] e^(-lambda t) r^(-alpha) max(0, 1 - 2 alpha eps_i^2 / r)),
 * r = eps^T eps floored at eps_guard^2 (where floored, the last factor is 1); g[i] >= 1. */
void ntsmc_act_sampled_gain(int n, double Ts, double t, const double eps[], const double beta1[],
                            const double beta2[], double alpha, double lambda, double eps_guard, double g[]);

/* (P1) the implicit sign law: psi[i] = proj_[-1,1](s[i] / (Ts eta[i])). */
void ntsmc_act_implicit_sign(int n, const double s[], const double eta[], double Ts, double psi[]);

/* (P1) the s the implicit sign law plans: shat[i] = s[i] - Ts eta[i] psi[i], exactly 0 where
 * |s[i]| <= Ts eta[i]. */
void ntsmc_act_implicit_sign_next(int n, const double s[], const double eta[], double Ts, double shat[]);

/* The iterations the solve of ntsmc_act_zoh_accel may take at most (it stops at a bracket of a few ulp). */
#define NTSMC_ACT_ZOH_ITERATIONS 100

/* (I6) the error acceleration a, held over [t, t + Ts], that takes the nominal motion from (eps, deps)
 * to the guarded surface (3) value target[i] at t + Ts: the one root of a scalar equation in the
 * norm of the next error, by Newton safeguarded by bisection (docs/equations.md). */
void ntsmc_act_zoh_accel(int n, double Ts, double t, const double eps[], const double deps[],
                         const double target[], const double beta1[], const double beta2[], double alpha,
                         double lambda, double eps_guard, double a[]);

#endif
