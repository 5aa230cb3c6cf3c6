/* ntsmc C core: surface (3), A (21), NTSMC (20), ST-NTSMC (28)-(30) in the
 * convention of (32), C-TSMC (52), the two-link arm (47)-(49), RK4 and the
 * sampled-data closed loop. Derivations and conventions: docs/equations.md.
 *
 * The floating-point evaluation order follows the formulas as written in
 * docs/equations.md (left to right), so that this implementation and the
 * independent Python one round the same way to within a few ulps. */
#include "ntsmc_core.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ntsmc_linalg.h"

/* Built into the shared library with -fvisibility=hidden, only the API is
 * exported; inside an FMU nothing of the core is. */
#if defined(NTSMC_SHARED_BUILD) && defined(__GNUC__)
#define NTSMC_EXPORT __attribute__((visibility("default")))
#else
#define NTSMC_EXPORT
#endif

#define N NTSMC_N /* the arm's joints */
#define NMAX NTSMC_NMAX
#if NTSMC_NMAX > NTSMC_LA_NMAX
#error "ntsmc_linalg.h solves at most NTSMC_LA_NMAX joints"
#endif

/* The helpers of the hot paths (the closed loop, RK4, the arm) are inlined into
 * them whatever the optimisation level decides: they are called several times
 * per step with the same arguments in registers. The laws are written once for a
 * joint count n and inlined twice: for n = 2 (the arm, the closed loop, the
 * two-joint FMUs) with n a constant, whose loops the compiler unrolls, and for any
 * n. The operations and their order are the same in both. */
#if defined(__GNUC__)
#define HOT static inline __attribute__((always_inline))
#elif defined(_MSC_VER)
#define HOT static __forceinline
#else
#define HOT static inline
#endif

static double sign_of(double x)
{
    return (x > 0.0) ? 1.0 : ((x < 0.0) ? -1.0 : 0.0); /* sign(0) = 0 */
}

/* sig(x)^p = |x|^p sign(x) */
static double sig_pow(double x, double p)
{
    return pow(fabs(x), p) * sign_of(x);
}

/* sig(x)^gamma and sig(x)^(2-gamma) of (52) from one pow: |x| |x|^(gamma-1) and
 * |x| / |x|^(gamma-1) (0 at x = 0); pow dominates the cost of the C-TSMC step. */
static void sig_pair(double x, double gamma, double *sig_g, double *sig_2g)
{
    const double ax = fabs(x), a = pow(ax, gamma - 1.0), sg = sign_of(x);
    const double q = a > 0.0 ? ax / a : 0.0; /* |x|^(2-gamma) */
    /* |x|^(2-gamma) <= max(|x|, 1) (2 - gamma in (0, 1)); a relation between ax and a = pow(ax, gamma - 1) that
     * the interval domain loses (ax / a over intervals reaches inf), stated for it with a margin for the
     * rounding of pow and of the quotient: an `admit` that tests/test_eva.py checks. */
    /*@ admit pow_quotient: \is_finite(q) && q <= ax + 2.0; */
    *sig_g = ax * a * sg;
    *sig_2g = q * sg;
}

/* ---- defaults --------------------------------------------------------- */

NTSMC_EXPORT void ntsmc_law_params_default(ntsmc_law_params *p)
{
    int i;
    p->law = NTSMC_LAW_ST_NTSMC;
    p->n = N;
    for (i = 0; i < NMAX; i++) {
        p->beta1[i] = 12.0; /* Table 1, ST-NTSMC */
        p->beta2[i] = 10.0;
        p->k1[i] = 9.0;     /* Table 1, ST-NTSMC */
        p->k2[i] = 5.0;
        p->eta[i] = 15.0;   /* not in the paper: NTSMC (20) has no Table 1 row */
        p->beta[i] = 10.0;  /* Table 1, C-TSMC */
        p->eta1[i] = 25.0;
        p->eta2[i] = 45.0;
    }
    p->alpha = 0.3;
    p->lambda = 3.0;
    p->eps_guard = 1e-9;
    p->boundary_layer = 0.05;
    p->gamma = 1.5;
    p->phi = 0.3;
    for (i = 0; i < NMAX; i++) p->tau_max[i] = (double)INFINITY; /* no limit */
    p->anti_windup = NTSMC_AW_CONDITIONED;
    p->discretisation = NTSMC_DISC_EXPLICIT;
}

NTSMC_EXPORT void ntsmc_arm_params_default(ntsmc_arm_params *a)
{
    a->m1 = 1.0;
    a->m2 = 1.0;
    a->l1 = 1.0;
    a->l2 = 1.0;
    a->g = 9.81;
}

NTSMC_EXPORT void ntsmc_reference_default(ntsmc_reference *r)
{
    const double pi = 3.14159265358979323846;
    int i;
    r->n = N;
    for (i = 0; i < NMAX; i++) { /* joints 3.. as joint 1 */
        r->offset[i] = 1.0;
        r->amplitude[i] = 0.2;
        r->phase[i] = 0.0;
    }
    r->omega = 0.5 * pi;
    r->phase[1] = -0.5 * pi; /* 1 - 0.2 cos(wt) = 1 + 0.2 sin(wt - pi/2) */
}

/* ---- parameter checks ------------------------------------------------- */

enum range_kind { POSITIVE, OPEN_UNIT, OPEN_1_2, NON_NEGATIVE, POSITIVE_OR_INF };

static const char *range_text(enum range_kind k)
{
    switch (k) {
    case POSITIVE: return "must be finite and > 0";
    case OPEN_UNIT: return "must be in (0, 1)";
    case OPEN_1_2: return "must be in (1, 2)";
    case NON_NEGATIVE: return "must be finite and >= 0";
    case POSITIVE_OR_INF: return "must be > 0 or inf (no limit)";
    }
    return "is out of range";
}

static int in_range(double v, enum range_kind k)
{
    if (k == POSITIVE_OR_INF) return v > 0.0; /* +inf allowed, NaN not */
    if (!isfinite(v)) return 0;
    switch (k) {
    case POSITIVE: return v > 0.0;
    case OPEN_UNIT: return v > 0.0 && v < 1.0;
    case OPEN_1_2: return v > 1.0 && v < 2.0;
    case NON_NEGATIVE: return v >= 0.0;
    case POSITIVE_OR_INF: return v > 0.0;
    }
    return 0;
}

/* The shortest of %.15g / %.17g that reads back as v, so 9.81 prints as 9.81. */
static void format_value(char *buf, size_t len, double v)
{
    snprintf(buf, len, "%.15g", v);
    if (isfinite(v) && strtod(buf, NULL) != v) snprintf(buf, len, "%.17g", v);
}

static void write_msg(char *msg, size_t len, const char *name, int index, double v, enum range_kind k)
{
    char val[32];
    if (msg == NULL || len == 0) return;
    format_value(val, sizeof val, v);
    if (index >= 0)
        snprintf(msg, len, "%s[%d] = %s is invalid: %s %s", name, index, val, name, range_text(k));
    else
        snprintf(msg, len, "%s = %s is invalid: %s %s", name, val, name, range_text(k));
}

static int check_scalar(const char *name, double v, enum range_kind k, char *msg, size_t len)
{
    if (in_range(v, k)) return 0;
    write_msg(msg, len, name, -1, v, k);
    return -1;
}

static int check_vector(const char *name, int n, const double v[], enum range_kind k, char *msg, size_t len)
{
    int i;
    for (i = 0; i < n; i++) {
        if (!in_range(v[i], k)) {
            write_msg(msg, len, name, i + 1, v[i], k); /* 1-based, as the FMI names */
            return -1;
        }
    }
    return 0;
}

static void clear_msg(char *msg, size_t len)
{
    if (msg != NULL && len > 0) msg[0] = '\0';
}

NTSMC_EXPORT int ntsmc_law_params_check(const ntsmc_law_params *p, char *msg, size_t len)
{
    clear_msg(msg, len);
    if ((int)p->law < (int)NTSMC_LAW_ST_NTSMC || (int)p->law > (int)NTSMC_LAW_C_TSMC) {
        if (msg != NULL && len > 0)
            snprintf(msg, len, "law = %d is invalid: law must be an integer in 0..4 "
                     "(0 st-ntsmc, 1 ntsmc-sign, 2 ntsmc-sat, 3 ntsmc-smooth, 4 c-tsmc)", (int)p->law);
        return -1;
    }
    if (p->n < 1 || p->n > NMAX) {
        if (msg != NULL && len > 0)
            snprintf(msg, len, "n = %d is invalid: the joint count n must be an integer in 1..%d", p->n, NMAX);
        return -1;
    }
    if (check_vector("beta1", p->n, p->beta1, POSITIVE, msg, len)) return -1;
    if (check_vector("beta2", p->n, p->beta2, POSITIVE, msg, len)) return -1;
    if (check_scalar("alpha", p->alpha, OPEN_UNIT, msg, len)) return -1;
    if (check_scalar("lambda", p->lambda, POSITIVE, msg, len)) return -1;
    if (check_scalar("eps_guard", p->eps_guard, POSITIVE, msg, len)) return -1;
    if (check_vector("k1", p->n, p->k1, POSITIVE, msg, len)) return -1;
    if (check_vector("k2", p->n, p->k2, POSITIVE, msg, len)) return -1;
    if (check_vector("eta", p->n, p->eta, POSITIVE, msg, len)) return -1;
    if (check_scalar("boundary_layer", p->boundary_layer, POSITIVE, msg, len)) return -1;
    if (check_vector("beta", p->n, p->beta, POSITIVE, msg, len)) return -1;
    if (check_vector("eta1", p->n, p->eta1, POSITIVE, msg, len)) return -1;
    if (check_vector("eta2", p->n, p->eta2, POSITIVE, msg, len)) return -1;
    if (check_scalar("gamma", p->gamma, OPEN_1_2, msg, len)) return -1;
    if (check_scalar("phi", p->phi, OPEN_UNIT, msg, len)) return -1;
    if (check_vector("tau_max", p->n, p->tau_max, POSITIVE_OR_INF, msg, len)) return -1;
    if (p->anti_windup != NTSMC_AW_NONE && p->anti_windup != NTSMC_AW_CONDITIONED) {
        if (msg != NULL && len > 0)
            snprintf(msg, len, "anti_windup = %d is invalid: anti_windup must be one of none, conditioned "
                     "(or its code 0..1)", p->anti_windup);
        return -1;
    }
    if (p->discretisation != NTSMC_DISC_EXPLICIT && p->discretisation != NTSMC_DISC_IMPLICIT) {
        if (msg != NULL && len > 0)
            snprintf(msg, len, "discretisation = %d is invalid: discretisation must be one of explicit, implicit "
                     "(or its code 0..1)", p->discretisation);
        return -1;
    }
    if (p->discretisation == NTSMC_DISC_IMPLICIT && p->law != NTSMC_LAW_ST_NTSMC && p->law != NTSMC_LAW_NTSMC_SIGN) {
        if (msg != NULL && len > 0)
            snprintf(msg, len, "discretisation = 1 is invalid for law %d: implicit is defined for st-ntsmc (0) "
                     "and ntsmc-sign (1)", (int)p->law);
        return -1;
    }
    return 0;
}

NTSMC_EXPORT int ntsmc_arm_params_check(const ntsmc_arm_params *a, char *msg, size_t len)
{
    clear_msg(msg, len);
    if (check_scalar("m1", a->m1, POSITIVE, msg, len)) return -1;
    if (check_scalar("m2", a->m2, POSITIVE, msg, len)) return -1;
    if (check_scalar("l1", a->l1, POSITIVE, msg, len)) return -1;
    if (check_scalar("l2", a->l2, POSITIVE, msg, len)) return -1;
    if (check_scalar("g", a->g, NON_NEGATIVE, msg, len)) return -1;
    return 0;
}

NTSMC_EXPORT void ntsmc_terms49_default(ntsmc_terms49 *e)
{
    e->friction = 1;
    e->disturbance = 1;
    e->friction_scale = 1.0;
    e->disturbance_amplitude = 0.2;
    e->disturbance_frequency = 1.0;
}

NTSMC_EXPORT int ntsmc_terms49_check(const ntsmc_terms49 *e, char *msg, size_t len)
{
    clear_msg(msg, len);
    if (check_scalar("friction_scale", e->friction_scale, NON_NEGATIVE, msg, len)) return -1;
    if (check_scalar("disturbance_amplitude", e->disturbance_amplitude, NON_NEGATIVE, msg, len)) return -1;
    if (check_scalar("disturbance_frequency", e->disturbance_frequency, POSITIVE, msg, len)) return -1;
    return 0;
}

/* ---- reference (50) --------------------------------------------------- */

/* over n = r->n joints (a constant N in the closed loop) */
HOT void reference_at(const ntsmc_reference *r, int n, double t, double qd[], double qd_dot[], double qd_ddot[])
{
    int i;
    const double w = r->omega;
    for (i = 0; i < n; i++) {
        const double arg = w * t + r->phase[i];
        const double sn = sin(arg), cs = cos(arg); /* one sincos (see arm_trig) */
        qd[i] = r->offset[i] + r->amplitude[i] * sn;
        qd_dot[i] = r->amplitude[i] * w * cs;
        qd_ddot[i] = -r->amplitude[i] * w * w * sn;
    }
}

NTSMC_EXPORT void ntsmc_reference_eval(const ntsmc_reference *r, double t, double qd[], double qd_dot[],
                                       double qd_ddot[])
{
    reference_at(r, r->n, t, qd, qd_dot, qd_ddot);
}

/* ---- surface (3) and A (21) ------------------------------------------- */

HOT void surface_n(const ntsmc_law_params *p, int n, double t, const double eps[], const double deps[],
                            double s[], double A[])
{
    int i;
    const double eg2 = p->eps_guard * p->eps_guard;
    /* summed left to right: at n = 2, eps1^2 + eps2^2 as before */
    double r = eps[0] * eps[0];
    for (i = 1; i < n; i++) r = r + eps[i] * eps[i];
    /* Below the guard r is frozen at eps_guard^2: the terminal term becomes
     * linear in eps, and its time derivative loses the middle term of (21)
     * because r_g is then constant. */
    int guarded = 0;
    double el, ra, ela, mid = 0.0;
    /* one branch that sets both, so that a static analyser sees r >= eg2 where guarded is 0 */
    if (r < eg2) {
        guarded = 1;
        r = eg2;
    }
    el = exp(-p->lambda * t);
    ra = pow(r, -p->alpha);
    ela = el * ra;
    if (!guarded) {
        /* 2 alpha e^(-lambda t) r^(-alpha-1) (eps' deps), with r^(-alpha-1) = r^(-alpha) / r */
        double ed = eps[0] * deps[0];
        for (i = 1; i < n; i++) ed = ed + eps[i] * deps[i];
        mid = el * 2.0 * p->alpha * ra / r * ed;
    }
    for (i = 0; i < n; i++) {
        s[i] = deps[i] + p->beta1[i] * eps[i] + p->beta2[i] * ela * eps[i];
        /* (21) regrouped: e^(-lambda t) r^(-alpha) (deps - lambda eps) - mid eps */
        A[i] = ela * (deps[i] - p->lambda * eps[i]);
        if (!guarded) A[i] = A[i] - mid * eps[i];
    }
}

NTSMC_EXPORT void ntsmc_surface(const ntsmc_law_params *p, double t, const double eps[], const double deps[],
                                double s[], double A[])
{
    if (p->n == N)
        surface_n(p, N, t, eps, deps, s, A);
    else
        surface_n(p, p->n, t, eps, deps, s, A);
}

/* ---- arm (47)-(49) ---------------------------------------------------- */

/* The trigonometry of (48)-(49) at one q: sin and cos of q1 and q2, cos(q1 + q2).
 * Each value is computed once per state and shared by M, C, G and the friction F
 * (and, in the closed loop, by the controller's nominal model and the first RK4
 * stage of the plant at the same state). sin and cos of one argument are written
 * side by side in one block, where GCC and Clang make them one sincos call;
 * glibc's sincos returns exactly sin and cos, so the values are those of
 * separate calls. s1 is only needed by the friction F. */
typedef struct {
    double s1, c1, s2, c2, c12;
} arm_trig;

/* All five values (the true plant with friction). */
HOT void arm_trig_eval(const double q[N], arm_trig *tr)
{
    /* read once: a store to *tr could otherwise alias q and part the sin and cos calls */
    const double q1 = q[0], q2 = q[1];
    const double s1 = sin(q1), c1 = cos(q1), s2 = sin(q2), c2 = cos(q2), c12 = cos(q1 + q2);
    tr->s1 = s1;
    tr->c1 = c1;
    tr->s2 = s2;
    tr->c2 = c2;
    tr->c12 = c12;
}

/* Without s1 (set to 0): what M, C, G alone need. */
HOT void arm_trig_eval_mcg(const double q[N], arm_trig *tr)
{
    const double q1 = q[0], q2 = q[1];
    const double c1 = cos(q1), s2 = sin(q2), c2 = cos(q2), c12 = cos(q1 + q2);
    tr->s1 = 0.0;
    tr->c1 = c1;
    tr->s2 = s2;
    tr->c2 = c2;
    tr->c12 = c12;
}

/* The values the plant's terms e need at q. */
HOT void arm_trig_for(const ntsmc_terms49 *e, const double q[N], arm_trig *tr)
{
    if (e->friction)
        arm_trig_eval(q, tr);
    else
        arm_trig_eval_mcg(q, tr);
}

/* The parameter-only factors of (48), each the leading product of its term as
 * the formulas are written and evaluated (left to right), e.g. 2 l1 l2 m2 of
 * ((2 l1) l2 m2) cos q2: computed once per arm, they round as they would inside
 * the full expressions, so M, C, G are the same numbers bit for bit. */
typedef struct {
    double l22m2;      /* l2 l2 m2: m22, and the first term of m11 and m12 */
    double two_l1l2m2; /* 2 l1 l2 m2 (times cos q2 in m11) */
    double l11m12;     /* l1 l1 (m1 + m2) */
    double l1l2m2;     /* l1 l2 m2 (times cos q2 in m12) */
    double m2l1l2;     /* m2 l1 l2 (times sin q2: h) */
    double m2l2g;      /* m2 l2 g (times cos(q1 + q2)) */
    double m12l1g;     /* (m1 + m2) l1 g (times cos q1) */
    double det_floor;  /* half the lower bound l1^2 l2^2 m2 m1 of det M (arm_const_guarded; else 0) */
} arm_const;

static void arm_const_of(const ntsmc_arm_params *a, arm_const *k)
{
    const double m1 = a->m1, m2 = a->m2, l1 = a->l1, l2 = a->l2, g = a->g;
    k->l22m2 = l2 * l2 * m2;
    k->two_l1l2m2 = 2.0 * l1 * l2 * m2;
    k->l11m12 = l1 * l1 * (m1 + m2);
    k->l1l2m2 = l1 * l2 * m2;
    k->m2l1l2 = m2 * l1 * l2;
    k->m2l2g = m2 * l2 * g;
    k->m12l1g = (m1 + m2) * l1 * g;
    k->det_floor = 0.0;
}

/* The factors of arm_const_of with the guard of the solve of (47) (ntsmc_arm_rk4): det M of (48) is
 * l1^2 l2^2 m2 (m1 + m2 (1 - c^2)) >= L = l1^2 l2^2 m2 m1 over the reals for the computed c = cos q2 (|c| <= 1),
 * a relation of the entries that an interval analysis loses; the guard det M >= L / 2 states it for the
 * computed det, so that the analysis sees det M >= L / 2 > 0 at the division. Rounding (u = 2^-53,
 * gamma_k = k u / (1 - k u), no underflow or overflow): the entries as arm_terms_trig forms them are within
 * gamma_5 (m11) and gamma_4 (m12) of |m11|', |m12|', the sums of their terms' absolute values, so det M as
 * ntsmc_la_det2 forms it is within gamma_10 (|m11|' m22 + |m12|'^2) <= 2 gamma_10 K L of the real det of its c,
 * where K = 1 + (m2 / m1) (1 + l2 / l1)^2 bounds (l2^2 m2 + 2 l1 l2 m2 + l1^2 (m1 + m2)) m22 / L and
 * (l2^2 m2 + l1 l2 m2)^2 / L; L / 2 as formed below is at most (1 + gamma_5) L / 2 (five roundings). So the
 * guard never refuses an arm with K <= (1 - gamma_5) / (4 gamma_10), about 2.2e14: every arm of the analysis
 * box (masses and lengths in [ARM_LO, ARM_HI] of ntsmc_contracts.h, K <= 1 + 100 * 101^2), and every arm whose
 * M is not singular to working precision (the linalg rule refuses a pivot at a condition number near 1e14).
 * tests/test_eva.py (the box, the bound) and tests/test_native.py (the refusals) check both sides. */
static void arm_const_guarded(const ntsmc_arm_params *a, arm_const *k)
{
    arm_const_of(a, k);
    k->det_floor = 0.5 * (a->l1 * a->l1) * (a->l2 * a->l2) * (a->m2 * a->m1);
}

/* M, C, G of (48) from the arm's factors and the trigonometry of q:
 * m11 = l2^2 m2 + 2 l1 l2 m2 c2 + l1^2 (m1 + m2), m12 = l2^2 m2 + l1 l2 m2 c2,
 * m22 = l2^2 m2, h = m2 l1 l2 s2, C = (-h qdot2^2 - 2 h qdot1 qdot2, h qdot1^2),
 * G = (m2 l2 g c12 + (m1 + m2) l1 g c1, m2 l2 g c12). */
HOT void arm_terms_trig(const arm_const *k, const arm_trig *tr, const double qdot[N],
                           double M[N * N], double C[N], double G[N])
{
    const double c1 = tr->c1, c2 = tr->c2, s2 = tr->s2, c12 = tr->c12;
    const double m11 = k->l22m2 + k->two_l1l2m2 * c2 + k->l11m12;
    const double m12 = k->l22m2 + k->l1l2m2 * c2;
    const double m22 = k->l22m2;
    const double h = k->m2l1l2 * s2;
    M[0] = m11;
    M[1] = m12;
    M[2] = m12;
    M[3] = m22;
    C[0] = -h * (qdot[1] * qdot[1]) - 2.0 * h * qdot[0] * qdot[1];
    C[1] = h * (qdot[0] * qdot[0]);
    G[0] = k->m2l2g * c12 + k->m12l1g * c1;
    G[1] = k->m2l2g * c12;
}

NTSMC_EXPORT void ntsmc_arm_terms(const ntsmc_arm_params *a, const double q[N], const double qdot[N],
                                  double M[N * N], double C[N], double G[N])
{
    arm_trig tr;
    arm_const k;
    arm_const_of(a, &k);
    arm_trig_eval_mcg(q, &tr);
    arm_terms_trig(&k, &tr, qdot, M, C, G);
}

/* tau_d(t) of (49) as e scales it: amplitude [sin(w t), cos(2 w t)]. */
HOT void disturbance_at(const ntsmc_terms49 *e, double t, double d[N])
{
    const double wt = e->disturbance_frequency * t;
    d[0] = e->disturbance_amplitude * sin(wt);
    d[1] = e->disturbance_amplitude * cos(2.0 * wt);
}

/* qddot of (47) from the trigonometry of q and tau_d (d, read only if e->disturbance); 0, or, guarded (k from
 * arm_const_guarded), -1 (qddot untouched) where det M is below k->det_floor, not positive or not finite.
 * guarded is a constant at each call, so that each inlined copy holds one of the two tests. */
HOT int arm_accel_trig(const arm_const *k, int guarded, const ntsmc_terms49 *e, const arm_trig *tr,
                       const double d[N], const double qdot[N], const double tau[N], double qddot[N])
{
    double M[N * N], C[N], G[N], rhs[N], det;
    int i;
    arm_terms_trig(k, tr, qdot, M, C, G);
    for (i = 0; i < N; i++) rhs[i] = tau[i] - C[i] - G[i];
    /* at the printed values the scale factors are exactly 1 and 0.2: (49) to the bit */
    if (e->friction) {
        rhs[0] = rhs[0] + e->friction_scale * (qdot[0] + 2.0 * tr->s1);
        rhs[1] = rhs[1] + e->friction_scale * (0.5 * tr->s2);
    }
    if (e->disturbance) {
        rhs[0] = rhs[0] + d[0];
        rhs[1] = rhs[1] + d[1];
    }
    /* M of (48) is positive definite for m, l > 0: det = l1^2 l2^2 m2 (m1 + m2 sin^2 q2). The solve is
     * ntsmc_la_solve2's arithmetic; unguarded, a det it refuses gives NaN (the plant's, as ntsmc/linalg.py's). */
    det = ntsmc_la_det2(M);
    if (guarded) {
        if (!(det >= k->det_floor) || !(det > 0.0) || !isfinite(det)) return -1;
    } else if (det == 0.0 || !isfinite(det)) {
        qddot[0] = (double)NAN;
        qddot[1] = (double)NAN;
        return 0;
    }
    ntsmc_la_cramer2(M, rhs, det, qddot);
    return 0;
}

NTSMC_EXPORT void ntsmc_arm_accel(const ntsmc_arm_params *a, const ntsmc_terms49 *e, double t,
                                  const double q[N], const double qdot[N], const double tau[N],
                                  double qddot[N])
{
    arm_trig tr;
    arm_const k;
    double d[N] = {0.0, 0.0};
    arm_const_of(a, &k);
    arm_trig_for(e, q, &tr);
    if (e->disturbance) disturbance_at(e, t, d);
    (void)arm_accel_trig(&k, 0, e, &tr, d, qdot, tau, qddot); /* unguarded: always 0 */
}

/* dx of the state x = (q, qdot) from the trigonometry of x's q and tau_d at the stage time; arm_accel_trig's
 * status. */
HOT int arm_deriv(const arm_const *k, int guarded, const ntsmc_terms49 *e, const arm_trig *tr,
                  const double d[N], const double x[2 * N], const double tau[N], double dx[2 * N])
{
    dx[0] = x[2];
    dx[1] = x[3];
    return arm_accel_trig(k, guarded, e, tr, d, x + N, tau, dx + N);
}

/* Whether m holds tau_d at t for e's amplitude and frequency, all bit for bit
 * (memcmp: -0.0 and 0.0 are different times here, sin(-0.0) = -0.0). */
HOT int memo_hit(const ntsmc_rk4_memo *m, const ntsmc_terms49 *e, double t)
{
    return m->valid && memcmp(&m->t, &t, sizeof t) == 0
           && memcmp(&m->amplitude, &e->disturbance_amplitude, sizeof m->amplitude) == 0
           && memcmp(&m->frequency, &e->disturbance_frequency, sizeof m->frequency) == 0;
}

HOT void memo_store(ntsmc_rk4_memo *m, const ntsmc_terms49 *e, double t, const double d[N])
{
    m->valid = 1;
    m->t = t;
    m->amplitude = e->disturbance_amplitude;
    m->frequency = e->disturbance_frequency;
    m->d[0] = d[0];
    m->d[1] = d[1];
}

/* ntsmc_arm_rk4 with two reuses of values already computed, so every stage sees
 * the numbers it would compute itself:
 * - tr0, if not NULL, is the trigonometry of the initial x (the caller's, at the
 *   same state), used by the first stage of the first step;
 * - memo (not NULL) carries tau_d of the last stage time to the next step's first
 *   stage, across calls too, when that time is the same double (t + h of one
 *   step and the next step's t are often, not always, equal).
 * Stages 2 and 3 share the time tj + h/2 and so one tau_d.
 * 0, or, guarded (a from arm_const_guarded), -1 at the first stage whose solve it refuses (x then holds
 * the substeps before it). */
HOT int arm_rk4(const arm_const *a, int guarded, const ntsmc_terms49 *e, double t, double Ts, int n_sub,
                const double tau[N], double x[2 * N], const arm_trig *tr0, ntsmc_rk4_memo *memo)
{
    const double h = Ts / n_sub;
    const int dist = e->disturbance;
    double k1[2 * N], k2[2 * N], k3[2 * N], k4[2 * N], xs[2 * N];
    double d0[N] = {0.0, 0.0}, dh[N] = {0.0, 0.0}, d1[N] = {0.0, 0.0};
    arm_trig tr;
    int j, i;
    for (j = 0; j < n_sub; j++) {
        /* stage times from the step index, not accumulated */
        const double tj = t + j * h, tm = tj + 0.5 * h, te = tj + h;
        if (dist) {
            if (memo_hit(memo, e, tj)) {
                d0[0] = memo->d[0];
                d0[1] = memo->d[1];
            } else {
                disturbance_at(e, tj, d0);
            }
            disturbance_at(e, tm, dh);
            disturbance_at(e, te, d1);
            memo_store(memo, e, te, d1);
        }
        if (j == 0 && tr0 != NULL)
            tr = *tr0;
        else
            arm_trig_for(e, x, &tr);
        if (arm_deriv(a, guarded, e, &tr, d0, x, tau, k1) != 0) return -1;
        for (i = 0; i < 2 * N; i++) xs[i] = x[i] + 0.5 * h * k1[i];
        arm_trig_for(e, xs, &tr);
        if (arm_deriv(a, guarded, e, &tr, dh, xs, tau, k2) != 0) return -1;
        for (i = 0; i < 2 * N; i++) xs[i] = x[i] + 0.5 * h * k2[i];
        arm_trig_for(e, xs, &tr);
        if (arm_deriv(a, guarded, e, &tr, dh, xs, tau, k3) != 0) return -1;
        for (i = 0; i < 2 * N; i++) xs[i] = x[i] + h * k3[i];
        arm_trig_for(e, xs, &tr);
        if (arm_deriv(a, guarded, e, &tr, d1, xs, tau, k4) != 0) return -1;
        for (i = 0; i < 2 * N; i++) x[i] = x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    return 0;
}

NTSMC_EXPORT int ntsmc_arm_rk4(const ntsmc_arm_params *a, const ntsmc_terms49 *e, double t, double Ts,
                               int n_sub, const double tau[N], double x[2 * N])
{
    ntsmc_rk4_memo memo;
    arm_const k;
    double xs[2 * N];
    int i;
    memo.valid = 0;
    arm_const_guarded(a, &k);
    for (i = 0; i < 2 * N; i++) xs[i] = x[i];
    if (arm_rk4(&k, 1, e, t, Ts, n_sub, tau, xs, NULL, &memo) != 0) return -1; /* x untouched */
    for (i = 0; i < 2 * N; i++) x[i] = xs[i];
    return 0;
}

NTSMC_EXPORT void ntsmc_arm_rk4_memo(const ntsmc_arm_params *a, const ntsmc_terms49 *e, double t, double Ts,
                                     int n_sub, const double tau[N], double x[2 * N], ntsmc_rk4_memo *memo)
{
    arm_const k;
    arm_const_of(a, &k);
    (void)arm_rk4(&k, 0, e, t, Ts, n_sub, tau, x, NULL, memo); /* unguarded: always 0 */
}

/* ---- control laws ----------------------------------------------------- */

/* f = M0^{-1} h0 as ntsmc_control computes it (ntsmc_la_nominal_solve: the rule of
 * ntsmc_linalg.h at every n, n = 2 by the explicit 2 x 2 inverse); 0, or -1 if M0 is refused. */
HOT int nominal_solve(int n, const double M0[], const double h0[], double f[])
{
    int bi, bj;
    return ntsmc_la_nominal_solve(n, M0, h0, f, &bi, &bj) == NTSMC_LA_OK ? 0 : -1;
}

NTSMC_EXPORT int ntsmc_nominal_check(int n, const double M0[], char *msg, size_t len)
{
    double L[NMAX * NMAX];
    int bi = 0, bj = 0, why;
    clear_msg(msg, len);
    if (n < 1 || n > NMAX) {
        if (msg != NULL && len > 0)
            snprintf(msg, len, "n = %d is invalid: the joint count n must be an integer in 1..%d", n, NMAX);
        return -1;
    }
    why = ntsmc_la_cholesky(n, M0, L, &bi, &bj);
    if (why == NTSMC_LA_OK) return 0;
    ntsmc_la_message(n, M0, why, bi, bj, "the nominal inertia", "M0", msg, len);
    return -1;
}

/* y = M x, M row-major n x n, each row summed left to right (n = 2: as the 2 x 2 product) */
HOT void matvec(int n, const double M[], const double x[], double y[])
{
    int i, j;
    for (i = 0; i < n; i++) {
        double v = M[i * n] * x[0];
        for (j = 1; j < n; j++) v = v + M[i * n + j] * x[j];
        y[i] = v;
    }
}

/* The state at t_{k+1}: (30) by forward Euler or (I1)-(I5), conditioned by (S2)-(S4).
 * The state layout (ntsmc_actuator.h) for n joints: z[n], dhat[n], spred[n], primed. */
HOT void act_next(const ntsmc_law_params *p, ntsmc_law law, int n, int implicit, int unlimited, double Ts,
                  const double M0[], const double s[], const double uc[], const double u[], const double shat[],
                  const double zp[], const double dhat[], const double gain[], const double *st, double *next)
{
    double step[NMAX], dw[NMAX], Z[NMAX], zn[NMAX], dn[NMAX], sp[NMAX], Minv[NMAX * NMAX];
    int i;
    if (law != NTSMC_LAW_ST_NTSMC && !(law == NTSMC_LAW_NTSMC_SIGN && implicit)) { /* no state */
        if (next != st) memcpy(next, st, sizeof(double) * NTSMC_ACT_STATE_LEN(n));
        return;
    }
    for (i = 0; i < n; i++) {
        zn[i] = st[i];
        step[i] = implicit ? zp[i] - st[i] : -Ts * p->k2[i] * sign_of(s[i]);
    }
    /* unlimited: ntsmc_act_limited is 0. M0 was accepted by nominal_solve, so its inverse exists (a refusal
     * would leave the update unconditioned, never read an unwritten factor). The test is the branch itself, not a
     * flag, so that a static analyser sees Minv written wherever the branch is taken. */
    if (p->anti_windup == NTSMC_AW_CONDITIONED && !unlimited && ntsmc_act_limited(n, p->tau_max)
        && ntsmc_la_nominal_inverse(n, M0, Minv) == NTSMC_LA_OK) {
        const double zero[NMAX] = {0.0};
        ntsmc_act_shortfall(n, Minv, u, uc, dw);
        ntsmc_act_z_box(n, Minv, p->tau_max, Z);
        ntsmc_act_conditioned(n, step, dw, Z, zn);
        for (i = 0; i < n; i++) {
            dn[i] = dhat[i];
            sp[i] = shat[i] + Ts * (gain[i] * dw[i]); /* the prediction with the torque applied */
        }
        ntsmc_act_conditioned(n, zero, zero, Z, dn);
    } else {
        for (i = 0; i < n; i++) {
            zn[i] = implicit ? zp[i] : st[i] + step[i];
            dn[i] = dhat[i];
            sp[i] = shat[i];
        }
    }
    for (i = 0; i < n; i++) {
        next[i] = zn[i];
        next[n + i] = implicit ? dn[i] : st[n + i];
        next[2 * n + i] = implicit ? sp[i] : st[2 * n + i];
    }
    next[3 * n] = 1.0;
}

/* The laws are evaluated as printed, with the nominal model's f = -M0^{-1} h0
 * and b^{-1} = M0: (20)/(28)-(30) u = -M0 [f - qd_ddot + beta1 edot + beta2 A + sw],
 * (52) in its generic form u = M0 [v - f]. The actuator (ntsmc_actuator.h) enters
 * in three places: the implicit switching term sw, the saturation of u, and the
 * state update (act_next). st is the controller state of NTSMC_ACT_STATE_LEN(n)
 * doubles (z first); next, if not NULL, receives the state at t_{k+1}. */
HOT int control_n(const ntsmc_law_params *p, ntsmc_law law, int n, int implicit, int unlimited, double Ts,
                  double t, const double q[], const double qdot[],
                  const double qd[], const double qd_dot[], const double qd_ddot[],
                  const double M0[], const double h0[],
                  const double *st, double u[], double s[], double *next)
{
    double e[NMAX], ed[NMAX], A[NMAX], f[NMAX], v[NMAX], sw[NMAX], Mv[NMAX], uc[NMAX], gain[NMAX];
    double shat[NMAX], zp[NMAX], dhat[NMAX]; /* the implicit scheme's; act_next reads them in any case */
    const double *z = st;
    int i = 0;
    do { /* n >= 1: joint 1 is always written, as GCC's uninitialised-use analysis sees */
        e[i] = q[i] - qd[i];
        ed[i] = qdot[i] - qd_dot[i];
        gain[i] = 1.0;
        shat[i] = zp[i] = dhat[i] = uc[i] = 0.0;
    } while (++i < n);
    if (nominal_solve(n, M0, h0, f) != 0) {
        if (law == NTSMC_LAW_C_TSMC)
            for (i = 0; i < n; i++) {
                double sg, s2g;
                sig_pair(ed[i], p->gamma, &sg, &s2g);
                s[i] = e[i] + p->beta[i] * sg;
            }
        else
            surface_n(p, n, t, e, ed, s, A);
        for (i = 0; i < n; i++) u[i] = 0.0;
        return -1;
    }
    for (i = 0; i < n; i++) f[i] = -f[i];
    if (law == NTSMC_LAW_C_TSMC) {
        /* s = e + beta sig(edot)^gamma,
         * v = qd_ddot - beta^-1 gamma^-1 sig(edot)^(2-gamma) - eta1 s - eta2 sig(s)^phi */
        for (i = 0; i < n; i++) {
            double sg, s2g;
            sig_pair(ed[i], p->gamma, &sg, &s2g);
            s[i] = e[i] + p->beta[i] * sg;
            v[i] = qd_ddot[i] - s2g / (p->beta[i] * p->gamma)
                   - p->eta1[i] * s[i] - p->eta2[i] * sig_pow(s[i], p->phi);
            v[i] = v[i] - f[i];
        }
        matvec(n, M0, v, u);
        if (!unlimited) ntsmc_act_saturate(n, p->tau_max, u, u); /* else (S1) is the identity */
        if (next != NULL && next != st) memcpy(next, st, sizeof(double) * NTSMC_ACT_STATE_LEN(n));
        return 0;
    }
    surface_n(p, n, t, e, ed, s, A);
    if (implicit && (law == NTSMC_LAW_ST_NTSMC || law == NTSMC_LAW_NTSMC_SIGN)) {
        /* (I5) the residual of the last prediction, as an error acceleration through the gain (I6'); (I1)-(I4)
         * or (P1) the next s planned, shat; (I6) the held error acceleration that lands the nominal motion on
         * shat, less the estimate dhat */
        double a[NMAX];
        ntsmc_act_sampled_gain(n, Ts, t, e, p->beta1, p->beta2, p->alpha, p->lambda, p->eps_guard, gain);
        for (i = 0; i < n; i++)
            dhat[i] = st[3 * n] != 0.0 ? st[n + i] + (s[i] - st[2 * n + i]) / (Ts * gain[i]) : st[n + i];
        if (law == NTSMC_LAW_ST_NTSMC) {
            for (i = 0; i < n; i++) {
                double sh, zq;
                (void)ntsmc_act_implicit_st(s[i], z[i], Ts, p->k1[i], p->k2[i], &sh, &zq);
                shat[i] = sh;
                zp[i] = zq;
            }
        } else {
            ntsmc_act_implicit_sign_next(n, s, p->eta, Ts, shat);
            for (i = 0; i < n; i++) zp[i] = z[i];
        }
        ntsmc_act_zoh_accel(n, Ts, t, e, ed, shat, p->beta1, p->beta2, p->alpha, p->lambda, p->eps_guard, a);
        for (i = 0; i < n; i++) v[i] = (f[i] - qd_ddot[i]) - (a[i] - dhat[i]);
    } else {
        /* the switching term sw of each joint; one loop per case, each unrolled for n = 2 */
        switch (law) {
        case NTSMC_LAW_ST_NTSMC:
            /* (30) with -z: the closed loop is exactly (32) */
            for (i = 0; i < n; i++) sw[i] = p->k1[i] * sqrt(fabs(s[i])) * sign_of(s[i]) - z[i];
            break;
        case NTSMC_LAW_NTSMC_SIGN:
            for (i = 0; i < n; i++) sw[i] = p->eta[i] * sign_of(s[i]);
            break;
        case NTSMC_LAW_NTSMC_SAT:
            for (i = 0; i < n; i++) {
                double r = s[i] / p->boundary_layer;
                r = r > 1.0 ? 1.0 : (r < -1.0 ? -1.0 : r);
                sw[i] = p->eta[i] * r;
            }
            break;
        case NTSMC_LAW_NTSMC_SMOOTH: {
            double nrm = s[0] * s[0];
            for (i = 1; i < n; i++) {
                const double si = s[i]; /* one value squared, >= 0 to an analyser too */
                nrm = nrm + si * si;
            }
            nrm = sqrt(nrm);
            for (i = 0; i < n; i++) sw[i] = p->eta[i] * (s[i] / (nrm + p->boundary_layer));
            break;
        }
        case NTSMC_LAW_C_TSMC:
        default:
            for (i = 0; i < n; i++) sw[i] = 0.0;
            break;
        }
        for (i = 0; i < n; i++) {
            v[i] = f[i] - qd_ddot[i] + p->beta1[i] * ed[i] + p->beta2[i] * A[i];
            v[i] = v[i] + sw[i];
        }
    }
    matvec(n, M0, v, Mv);
    for (i = 0; i < n; i++) uc[i] = -Mv[i];
    if (unlimited)
        for (i = 0; i < n; i++) u[i] = uc[i]; /* (S1) is the identity */
    else
        ntsmc_act_saturate(n, p->tau_max, uc, u);
    if (next != NULL) act_next(p, law, n, implicit, unlimited, Ts, M0, s, uc, u, shat, zp, dhat, gain, st, next);
    return 0;
}

/* 1 if every tau_max[i] is +inf: no limit, and (S1) is the identity (v > inf and
 * v < -inf are false for every v, NaN too), so the saturation is a copy. */
HOT int act_unlimited(int n, const double tau_max[])
{
    int i;
    for (i = 0; i < n; i++)
        if (!(tau_max[i] == (double)INFINITY)) return 0;
    return 1;
}

/* ntsmc_control_step for the arm's n = 2 and one law, compiled once per law and
 * not inlined: ntsmc_control_step jumps to it with its own arguments, and the
 * closed loop calls it (its register allocation kept apart from the loop's). */
#if defined(__GNUC__)
#define NOINLINE static __attribute__((noinline))
#elif defined(_MSC_VER)
#define NOINLINE static __declspec(noinline)
#else
#define NOINLINE static
#endif
#define CONTROL_STEP_ARGS                                                                                       \
    const ntsmc_law_params *p, double Ts, double t, const double q[], const double qdot[], const double qd[],   \
        const double qd_dot[], const double qd_ddot[], const double M0[], const double h0[], const double *st,  \
        double u[], double s[], double *next
#define CONTROL2(name, LAW)                                                                                     \
    NOINLINE int name(CONTROL_STEP_ARGS)                                                                        \
    {                                                                                                           \
        return control_n(p, LAW, N, p->discretisation == NTSMC_DISC_IMPLICIT, act_unlimited(N, p->tau_max), Ts, \
                         t, q, qdot, qd, qd_dot, qd_ddot, M0, h0, st, u, s, next);                              \
    }
CONTROL2(control2_st, NTSMC_LAW_ST_NTSMC)
CONTROL2(control2_sign, NTSMC_LAW_NTSMC_SIGN)
CONTROL2(control2_sat, NTSMC_LAW_NTSMC_SAT)
CONTROL2(control2_smooth, NTSMC_LAW_NTSMC_SMOOTH)
CONTROL2(control2_ctsmc, NTSMC_LAW_C_TSMC)

/* any n, any law code */
NOINLINE int control_any(CONTROL_STEP_ARGS)
{
    return control_n(p, p->law, p->n, p->discretisation == NTSMC_DISC_IMPLICIT, act_unlimited(p->n, p->tau_max), Ts,
                     t, q, qdot, qd, qd_dot, qd_ddot, M0, h0, st, u, s, next);
}

typedef int (*control_fn)(CONTROL_STEP_ARGS);

/* the control of p: one of the n = 2 laws, else the general one */
static control_fn control_of(const ntsmc_law_params *p)
{
    if (p->n == N) {
        switch (p->law) {
        case NTSMC_LAW_ST_NTSMC: return control2_st;
        case NTSMC_LAW_NTSMC_SIGN: return control2_sign;
        case NTSMC_LAW_NTSMC_SAT: return control2_sat;
        case NTSMC_LAW_NTSMC_SMOOTH: return control2_smooth;
        case NTSMC_LAW_C_TSMC: return control2_ctsmc;
        }
    }
    return control_any;
}

#define CONTROL_STEP_PASS p, Ts, t, q, qdot, qd, qd_dot, qd_ddot, M0, h0, st, u, s, next

/* control_of(p) called directly (each a tail call with these same arguments) */
NTSMC_EXPORT int ntsmc_control_step(CONTROL_STEP_ARGS)
{
    if (p->n == N) {
        switch (p->law) {
        case NTSMC_LAW_ST_NTSMC: return control2_st(CONTROL_STEP_PASS);
        case NTSMC_LAW_NTSMC_SIGN: return control2_sign(CONTROL_STEP_PASS);
        case NTSMC_LAW_NTSMC_SAT: return control2_sat(CONTROL_STEP_PASS);
        case NTSMC_LAW_NTSMC_SMOOTH: return control2_smooth(CONTROL_STEP_PASS);
        case NTSMC_LAW_C_TSMC: return control2_ctsmc(CONTROL_STEP_PASS);
        }
    }
    return control_any(CONTROL_STEP_PASS);
}

NTSMC_EXPORT int ntsmc_control(const ntsmc_law_params *p, double t,
                               const double q[], const double qdot[],
                               const double qd[], const double qd_dot[], const double qd_ddot[],
                               const double M0[], const double h0[],
                               const double z[], double u[], double s[])
{
    double st[NTSMC_ACT_STATE_LEN(NMAX)] = {0.0};
    ntsmc_law_params pe = *p;
    int i;
    pe.discretisation = NTSMC_DISC_EXPLICIT; /* no Ts here: the explicit switching term */
    for (i = 0; i < p->n && i < NMAX; i++) st[i] = z[i];
    return ntsmc_control_step(&pe, 1.0, t, q, qdot, qd, qd_dot, qd_ddot, M0, h0, st, u, s, NULL);
}

NTSMC_EXPORT void ntsmc_integral_update(const ntsmc_law_params *p, double Ts, const double s[], double z[])
{
    int i;
    if (p->law != NTSMC_LAW_ST_NTSMC) return; /* only ST-NTSMC has a state */
    for (i = 0; i < p->n; i++) z[i] = z[i] - Ts * p->k2[i] * sign_of(s[i]);
}

/* ---- closed loop ------------------------------------------------------ */

NTSMC_EXPORT int ntsmc_loop_config_check(const ntsmc_loop_config *cfg, char *msg, size_t len)
{
    int i;
    char sub[200];
    clear_msg(msg, len);
    if (ntsmc_law_params_check(&cfg->law, msg, len)) return -1;
    if (cfg->law.n != N || cfg->ref.n != N) {
        if (msg != NULL && len > 0)
            snprintf(msg, len, "n = %d is invalid: the closed loop drives the two-link arm (47), n must be %d",
                     cfg->law.n != N ? cfg->law.n : cfg->ref.n, N);
        return -1;
    }
    if (ntsmc_arm_params_check(&cfg->plant, sub, sizeof sub)) {
        if (msg != NULL && len > 0) snprintf(msg, len, "plant %s", sub);
        return -1;
    }
    if (ntsmc_arm_params_check(&cfg->nominal, sub, sizeof sub)) {
        if (msg != NULL && len > 0) snprintf(msg, len, "nominal %s", sub);
        return -1;
    }
    if (ntsmc_terms49_check(&cfg->terms, msg, len)) return -1;
    if (check_scalar("Ts", cfg->Ts, POSITIVE, msg, len)) return -1;
    if (cfg->n_sub < 1) {
        if (msg != NULL && len > 0) snprintf(msg, len, "n_sub = %d is invalid: n_sub must be an integer >= 1", cfg->n_sub);
        return -1;
    }
    for (i = 0; i < N; i++) {
        if (!isfinite(cfg->q0[i]) || !isfinite(cfg->qdot0[i]) || !isfinite(cfg->ref.offset[i])
            || !isfinite(cfg->ref.amplitude[i]) || !isfinite(cfg->ref.phase[i])) {
            if (msg != NULL && len > 0)
                snprintf(msg, len, "q0, qdot0 and the reference offset, amplitude, phase must be finite");
            return -1;
        }
    }
    if (check_scalar("omega", cfg->ref.omega, NON_NEGATIVE, msg, len)) return -1;
    return 0;
}

/* The loop of ntsmc_closed_loop with the law's n = 2 control (the function that
 * ntsmc_control_step calls, so the same bits) and the RK4 step of ntsmc_arm_rk4.
 * Each value the loop reads is in a local copy of cfg that no store to the output
 * rows can change. cfg was checked. */
static int closed_loop_run(const ntsmc_loop_config *cfg, control_fn control, size_t n_steps,
                           double *t, double *q, double *qdot, double *e, double *edot,
                           double *s, double *u, double *z)
{
    const ntsmc_law_params lp = cfg->law;
    const ntsmc_reference ref = cfg->ref;
    const double Ts = cfg->Ts;
    const int n_sub = cfg->n_sub;
    const ntsmc_terms49 terms = cfg->terms;
    double x[2 * N], zk[NTSMC_ACT_STATE_LEN(N)] = {0.0}, qd[N], qd_dot[N], qd_ddot[N], M0[N * N], C0[N], G0[N],
        h0[N];
    arm_trig tr;
    arm_const kn, kp; /* the nominal and the true arm */
    ntsmc_rk4_memo memo;
    size_t k;
    int i;
    memo.valid = 0;
    arm_const_of(&cfg->nominal, &kn);
    arm_const_of(&cfg->plant, &kp);
    for (i = 0; i < N; i++) {
        x[i] = cfg->q0[i];
        x[N + i] = cfg->qdot0[i];
    }
    for (k = 0; k <= n_steps; k++) {
        const double tk = (double)k * Ts;
        double *uk = u + N * k, *sk = s + N * k, z_row[N];
        reference_at(&ref, N, tk, qd, qd_dot, qd_ddot); /* ref.n = N (checked) */
        /* one trigonometry of x for the nominal model here and the plant's first RK4 stage */
        arm_trig_for(&terms, x, &tr);
        arm_terms_trig(&kn, &tr, x + N, M0, C0, G0);
        for (i = 0; i < N; i++) h0[i] = C0[i] + G0[i];
        /* z_{k+1} (and the implicit scheme's state) written over zk (the control's next may be its st) */
        for (i = 0; i < N; i++) z_row[i] = zk[i];
        if (control(&lp, Ts, tk, x, x + N, qd, qd_dot, qd_ddot, M0, h0, zk, uk, sk, zk) != 0)
            return -1;
        t[k] = tk;
        for (i = 0; i < N; i++) {
            (q + N * k)[i] = x[i];
            (qdot + N * k)[i] = x[N + i];
            (e + N * k)[i] = x[i] - qd[i];
            (edot + N * k)[i] = x[N + i] - qd_dot[i];
            (z + N * k)[i] = z_row[i];
        }
        if (k == n_steps) break; /* last row: computed, not applied */
        (void)arm_rk4(&kp, 0, &terms, tk, Ts, n_sub, uk, x, &tr, &memo); /* unguarded: always 0 */
    }
    return 0;
}

NTSMC_EXPORT int ntsmc_closed_loop(const ntsmc_loop_config *cfg, size_t n_steps,
                                   double *t, double *q, double *qdot, double *e, double *edot,
                                   double *s, double *u, double *z)
{
    if (ntsmc_loop_config_check(cfg, NULL, 0)) return -2;
    /* n = 2 and one of the five laws (checked): the law's own control */
    return closed_loop_run(cfg, control_of(&cfg->law), n_steps, t, q, qdot, e, edot, s, u, z);
}
