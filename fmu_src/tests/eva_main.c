/* The entry point of the absence-of-run-time-errors analysis (Frama-C EVA) of the controller's C:
 * builds every input nondeterministically over the registry's ranges intersected with the stated
 * analysis box (ntsmc_contracts.h, NTSMC_BOX_*), for every joint count n = 1..NTSMC_NMAX and all five
 * laws, with every actuator option, and calls the law evaluation with the actuator limits, the implicit
 * step and the state update (ntsmc_control_step), the integral update (ntsmc_integral_update) and the
 * delay predictor: its constant-acceleration step of an external M0, h0, and, from eva_delay.c, its
 * correction (correctionFor) and the built-in arm's RK4 step (ntsmc_arm_rk4). Each output is asserted
 * finite. Analysed only, never compiled into a binary: verification/eva.py runs it (frama-c -eva, see
 * there for the options and the record it writes). */
#include "__fc_builtin.h"
#include "ntsmc_core.h"
#include "ntsmc_linalg.h"

/* eva_delay.c */
void eva_delay_arm(void);
void eva_delay_correction(int n);

static double box(double lo, double hi)
{
    return Frama_C_double_interval(lo, hi);
}

/* a per-joint limit: finite in the box (limited 1), +inf, no limit (0), or either (2: each joint its own) */
static double limit(int limited)
{
    if (limited == 2) return Frama_C_interval(0, 1) ? box(NTSMC_BOX_GAIN_LO, NTSMC_BOX_GAIN_HI) : (double)INFINITY;
    return limited ? box(NTSMC_BOX_GAIN_LO, NTSMC_BOX_GAIN_HI) : (double)INFINITY;
}

/* a symmetric M0 (n x n, row-major) in the box: the diagonal in [M_LO, M_HI], |M0_ij| <= M_OFF off it */
static void ntsmc_box_inertia(int n, double M0[])
{
    int i, j;
    for (i = 0; i < n; i++) {
        M0[i * n + i] = box(NTSMC_BOX_M_LO, NTSMC_BOX_M_HI);
        for (j = 0; j < i; j++) M0[i * n + j] = M0[j * n + i] = box(-NTSMC_BOX_M_OFF, NTSMC_BOX_M_OFF);
    }
}

static void law_params(ntsmc_law_params *p, int n, int law, int limited)
{
    int i;
    p->law = (ntsmc_law)law;
    p->n = n;
    for (i = 0; i < NTSMC_NMAX; i++) {
        p->beta1[i] = box(NTSMC_BOX_GAIN_LO, NTSMC_BOX_GAIN_HI);
        p->beta2[i] = box(NTSMC_BOX_GAIN_LO, NTSMC_BOX_GAIN_HI);
        p->k1[i] = box(NTSMC_BOX_GAIN_LO, NTSMC_BOX_GAIN_HI);
        p->k2[i] = box(NTSMC_BOX_GAIN_LO, NTSMC_BOX_GAIN_HI);
        p->eta[i] = box(NTSMC_BOX_GAIN_LO, NTSMC_BOX_GAIN_HI);
        p->beta[i] = box(NTSMC_BOX_GAIN_LO, NTSMC_BOX_GAIN_HI);
        p->eta1[i] = box(NTSMC_BOX_GAIN_LO, NTSMC_BOX_GAIN_HI);
        p->eta2[i] = box(NTSMC_BOX_GAIN_LO, NTSMC_BOX_GAIN_HI);
        p->tau_max[i] = limit(limited);
        /* one state for both choices (the joint's limit in [GAIN_LO, +inf]), not 2^NMAX states */
        /*@ slevel merge; */
        ;
    }
    p->alpha = box(NTSMC_BOX_ALPHA_LO, NTSMC_BOX_ALPHA_HI);
    p->lambda = box(NTSMC_BOX_GAIN_LO, NTSMC_BOX_GAIN_HI);
    p->eps_guard = box(NTSMC_BOX_EPS_GUARD_LO, NTSMC_BOX_EPS_GUARD_HI);
    p->boundary_layer = box(NTSMC_BOX_GAIN_LO, NTSMC_BOX_GAIN_HI);
    p->gamma = box(NTSMC_BOX_GAMMA_LO, NTSMC_BOX_GAMMA_HI);
    p->phi = box(NTSMC_BOX_PHI_LO, NTSMC_BOX_PHI_HI);
    p->anti_windup = Frama_C_interval(NTSMC_AW_NONE, NTSMC_AW_CONDITIONED);
    p->discretisation = law <= (int)NTSMC_LAW_NTSMC_SIGN ? Frama_C_interval(NTSMC_DISC_EXPLICIT, NTSMC_DISC_IMPLICIT)
                                                          : NTSMC_DISC_EXPLICIT;
}

/* the law evaluation, the actuator, the implicit step, the state update and the integral update at n */
static void control(int n, int law, int limited)
{
    ntsmc_law_params p;
    double q[NTSMC_NMAX], qdot[NTSMC_NMAX], qd[NTSMC_NMAX], qd_dot[NTSMC_NMAX], qd_ddot[NTSMC_NMAX];
    double M0[NTSMC_NMAX * NTSMC_NMAX], h0[NTSMC_NMAX], u[NTSMC_NMAX], s[NTSMC_NMAX];
    double st[NTSMC_ACT_STATE_LEN(NTSMC_NMAX)], next[NTSMC_ACT_STATE_LEN(NTSMC_NMAX)], z[NTSMC_NMAX];
    int i, status;
    const double Ts = box(NTSMC_BOX_TS_LO, NTSMC_BOX_TS_HI), t = box(0.0, NTSMC_BOX_T_HI);
    law_params(&p, n, law, limited);
    for (i = 0; i < n; i++) {
        q[i] = box(-NTSMC_BOX_X, NTSMC_BOX_X);
        qdot[i] = box(-NTSMC_BOX_X, NTSMC_BOX_X);
        qd[i] = box(-NTSMC_BOX_X, NTSMC_BOX_X);
        qd_dot[i] = box(-NTSMC_BOX_X, NTSMC_BOX_X);
        qd_ddot[i] = box(-NTSMC_BOX_X, NTSMC_BOX_X);
        h0[i] = box(-NTSMC_BOX_X, NTSMC_BOX_X);
        st[i] = box(-NTSMC_BOX_X, NTSMC_BOX_X);
        st[n + i] = box(-NTSMC_BOX_X, NTSMC_BOX_X);
        st[2 * n + i] = box(-NTSMC_BOX_X, NTSMC_BOX_X);
    }
    st[3 * n] = Frama_C_interval(0, 1) ? 1.0 : 0.0; /* two states, each meeting the contract's disjunction */
    ntsmc_box_inertia(n, M0);
    /* next is written where M0 is accepted (0), u and s in any case: the two outcomes kept apart, so that
     * no state where next is unwritten is joined with one where it is */
    status = ntsmc_control_step(&p, Ts, t, q, qdot, qd, qd_dot, qd_ddot, M0, h0, st, u, s, next);
    /*@ split status; */
    if (status == 0)
        for (i = 0; i < NTSMC_ACT_STATE_LEN(n); i++) {
            /*@ assert finite_next: \is_finite(next[i]); */
        }
    for (i = 0; i < n; i++) {
        /*@ assert finite_u: \is_finite(u[i]); */
        /*@ assert finite_s: \is_finite(s[i]); */
        z[i] = st[i];
    }
    ntsmc_integral_update(&p, Ts, s, z);
    for (i = 0; i < n; i++) {
        /*@ assert finite_z: \is_finite(z[i]); */
    }
}

/* the delay predictor's step of an external model: x += h v + h^2/2 a, v += h a, a = M0^-1 (tau - h0)
 * (the built-in arm's RK4 step: eva_delay_arm) */
static void predictor(int n)
{
    double M0[NTSMC_NMAX * NTSMC_NMAX], rhs[NTSMC_NMAX], a[NTSMC_NMAX], x[2 * NTSMC_NMAX];
    int i, bi, bj;
    const double h = box(NTSMC_BOX_TS_LO, NTSMC_BOX_TS_HI);
    for (i = 0; i < n; i++) {
        x[i] = box(-NTSMC_BOX_X, NTSMC_BOX_X);
        x[n + i] = box(-NTSMC_BOX_X, NTSMC_BOX_X);
        rhs[i] = box(-NTSMC_BOX_X, NTSMC_BOX_X) - box(-NTSMC_BOX_X, NTSMC_BOX_X);
    }
    ntsmc_box_inertia(n, M0);
    if (ntsmc_la_nominal_solve(n, M0, rhs, a, &bi, &bj) == NTSMC_LA_OK)
        for (i = 0; i < n; i++) {
            x[i] += h * x[n + i] + 0.5 * h * h * a[i];
            x[n + i] += h * a[i];
            /*@ assert finite_x: \is_finite(x[i]) && \is_finite(x[n + i]); */
        }
}

/* The entry points, one an analysis (frama-c -main eva_N_LAW_LIMITED): one joint count, one law and one
 * limit case (every tau_max finite in the box: 1, every one +inf: 0, or each joint's either: 2), so that no
 * state of one is joined with another's; the predictor (its step of an external model and its correction;
 * at n = 2 the built-in arm's step too) with the first law. */
#define EVA_CASE(N, LAW, LIMITED)                                                                              \
    void eva_##N##_##LAW##_##LIMITED(void);                                                                    \
    void eva_##N##_##LAW##_##LIMITED(void)                                                                     \
    {                                                                                                         \
        control(N, LAW, LIMITED);                                                                             \
        if (LAW == NTSMC_LAW_ST_NTSMC) {                                                                      \
            predictor(N);                                                                                     \
            eva_delay_correction(N);                                                                          \
            if (N == NTSMC_N) eva_delay_arm();                                                                \
        }                                                                                                     \
    }
#define EVA_LIMITS(N, LAW) EVA_CASE(N, LAW, 0) EVA_CASE(N, LAW, 1) EVA_CASE(N, LAW, 2)
#define EVA_LAWS(N) EVA_LIMITS(N, 0) EVA_LIMITS(N, 1) EVA_LIMITS(N, 2) EVA_LIMITS(N, 3) EVA_LIMITS(N, 4)
EVA_LAWS(1)
EVA_LAWS(2)
EVA_LAWS(3)
EVA_LAWS(4)
EVA_LAWS(5)
EVA_LAWS(6)
EVA_LAWS(7)
EVA_LAWS(8)
