/* ntsmc actuator: saturation (S1), shortfall (S2), box (S3), conditioned
 * integrator (S4), implicit super-twisting (I1)-(I4), implicit sign (P1) and the
 * zero-order-hold landing (I6).
 * docs/equations.md, "Actuator limits", "Implicit discretisation". The order
 * of the floating-point operations is that of ntsmc/actuator.py. */
#include "ntsmc_actuator.h"
#include "ntsmc_core.h" /* NTSMC_NMAX */

#include <math.h>

#if defined(NTSMC_SHARED_BUILD) && defined(__GNUC__)
#define NTSMC_EXPORT __attribute__((visibility("default")))
#else
#define NTSMC_EXPORT
#endif

NTSMC_EXPORT int ntsmc_act_limited(int n, const double tau_max[])
{
    int i;
    for (i = 0; i < n; i++)
        if (isfinite(tau_max[i])) return 1;
    return 0;
}

/* v clamped to [-t, t]: the one clamp of the saturation (S1) and of the conditioned integrator's box (S4).
 * Its contract is proved by Frama-C's WP (verification/wp.py) in the real model, which is exact here: the body's
 * only floating-point operations are comparisons and a negation, both exact in IEEE 754 for finite operands; for
 * t = +inf the bound is no limit and the result is v (v > +inf and v < -inf are false for a finite v), finite as
 * EVA proves every output. EVA checks the preconditions at every call, in every analysis of verification/eva.py. */
/*@ requires finite_v: \is_finite(v);
    requires limit: \is_plus_infinity(t) || (\is_finite(t) && t >= 0.0);
    assigns \nothing;
    ensures within: \is_plus_infinity(t) || (-t <= \result && \result <= t); */
static double clamp(double v, double t)
{
    return v > t ? t : (v < -t ? -t : v);
}

NTSMC_EXPORT void ntsmc_act_saturate(int n, const double tau_max[], const double u[], double tau[])
{
    int i;
    for (i = 0; i < n; i++) tau[i] = clamp(u[i], tau_max[i]);
}

NTSMC_EXPORT void ntsmc_act_shortfall(int n, const double Minv[], const double tau[], const double u[], double dw[])
{
    int i, j;
    for (i = 0; i < n; i++) {
        double acc = Minv[i * n] * (tau[0] - u[0]);
        for (j = 1; j < n; j++) acc = acc + Minv[i * n + j] * (tau[j] - u[j]);
        dw[i] = acc;
    }
}

NTSMC_EXPORT void ntsmc_act_z_box(int n, const double Minv[], const double tau_max[], double Z[])
{
    int i, j;
    for (i = 0; i < n; i++) {
        double acc = 0.0;
        for (j = 0; j < n; j++) {
            /* tau_max is > 0 or +inf (the parameter check): +inf is the one infinity, and a comparison lets a
             * static analyser see tau_max[j] finite below it (fabs(M0^-1_ij) may be 0) */
            if (tau_max[j] == (double)INFINITY) {
                acc = (double)INFINITY;
                break;
            }
            acc = acc + fabs(Minv[i * n + j]) * tau_max[j];
        }
        Z[i] = acc;
    }
}

NTSMC_EXPORT void ntsmc_act_conditioned(int n, const double step[], const double dw[], const double Z[], double z[])
{
    int i;
    for (i = 0; i < n; i++) {
        const double st = (step[i] * dw[i] < 0.0) ? 0.0 : step[i];
        z[i] = clamp(z[i] + st, Z[i]);
    }
}

NTSMC_EXPORT double ntsmc_act_implicit_st(double s, double z, double Ts, double k1, double k2, double *shat,
                                          double *zp)
{
    const double w = s + Ts * z;
    const double th = Ts * Ts * k2;
    /* c = |w| - th, which is <= 0 exactly where |w| <= th (a difference of two doubles rounds to a value
     * of its own sign): the branch on c tells a static analyser that c > 0 under the square root */
    const double c = fabs(w) - th;
    double sigma, r;
    if (c <= 0.0) {
        /* ŝ = 0 and σ = w/θ ∈ [-1, 1]: the projection of the set-valued sign */
        sigma = w / th;
        r = 0.0;
        *shat = 0.0;
    } else {
        const double a = Ts * k1;
        sigma = w > 0.0 ? 1.0 : -1.0;
        r = 2.0 * c / (a + sqrt(a * a + 4.0 * c)); /* r = sqrt|ŝ|, r² + a r = c */
        *shat = sigma * (r * r);
    }
    *zp = z - Ts * k2 * sigma;
    return -k1 * (sigma * r) + *zp;
}

NTSMC_EXPORT void ntsmc_act_implicit_sign(int n, const double s[], const double eta[], double Ts, double psi[])
{
    int i;
    for (i = 0; i < n; i++) {
        const double r = s[i] / (Ts * eta[i]);
        psi[i] = r > 1.0 ? 1.0 : (r < -1.0 ? -1.0 : r);
    }
}

NTSMC_EXPORT void ntsmc_act_sampled_gain(int n, double Ts, double t, const double eps[], const double beta1[],
                                         const double beta2[], double alpha, double lambda, double eps_guard,
                                         double g[])
{
    double r = 0.0;
    const double floor = eps_guard * eps_guard;
    int i, floored = 0;
    for (i = 0; i < n; i++) r = r + eps[i] * eps[i];
    if (r < floor) { /* one branch that sets both: a static analyser sees r >= floor where floored is 0 */
        floored = 1;
        r = floor;
    }
    {
        const double decay_ra = exp(-lambda * t) * pow(r, -alpha);
        for (i = 0; i < n; i++) {
            /* the last factor of (I6) counted where it is >= 0: below (alpha > 1/2 only) g could reach 0 */
            const double f = floored ? 1.0 : 1.0 - 2.0 * alpha * (eps[i] * eps[i]) / r;
            const double shape = f > 0.0 ? f : 0.0;
            g[i] = 1.0 + 0.5 * Ts * (beta1[i] + beta2[i] * (decay_ra * shape));
        }
    }
}

NTSMC_EXPORT void ntsmc_act_implicit_sign_next(int n, const double s[], const double eta[], double Ts,
                                               double shat[])
{
    int i;
    for (i = 0; i < n; i++) {
        const double r = s[i] / (Ts * eta[i]);
        if (-1.0 <= r && r <= 1.0)
            shat[i] = 0.0; /* the projection branch: the deadbeat */
        else
            shat[i] = s[i] - Ts * eta[i] * (r > 0.0 ? 1.0 : -1.0);
    }
}

/* m' = ||eps'(m)||, with rho(m) and d||eps'||/dm, for the solve of ntsmc_act_zoh_accel:
 * eps'_i = b_i / (c_i + beta2_i rho), rho = decay max(m^2, floor)^(-alpha). */
static double zoh_norm(int n, double m, double decay, double floor, double alpha, const double b[],
                       const double c[], const double beta2[], double *rho_out, double *slope_out)
{
    const double r = m * m;
    const int floored = r < floor;
    /* the floor as a comparison of r itself (not of the flag), so that a static analyser sees r >= floor > 0
     * under the pow, whose r^(-alpha) is then at most floor^(-alpha) */
    const double rho = decay * pow(r < floor ? floor : r, -alpha);
    double acc = 0.0, dacc = 0.0, nw;
    int i;
    for (i = 0; i < n; i++) {
        const double den = c[i] + beta2[i] * rho;
        const double w = b[i] / den;
        acc = acc + w * w;
        dacc = dacc + (w * w) * (beta2[i] * rho / den);
    }
    nw = sqrt(acc);
    *rho_out = rho;
    if (floored || nw == 0.0) {
        *slope_out = 0.0;
    } else {
        /* Two relations the interval domain loses, stated for it (each an `admit` that tests/test_eva.py checks):
         * not floored, m m >= floor >= NTSMC_BOX_EPS_GUARD_LO^2 in the analysis box with m >= 0 (an iterate in
         * [lo, hi], lo >= 0), and every double m < EPS_GUARD_LO / 2 has m m < EPS_GUARD_LO^2 (rounding is
         * monotone), so 2 alpha / m is finite; and each factor beta2 rho / den <= 1 (den = c + beta2 rho), so
         * dacc <= acc (monotone rounding again) and dacc / nw <= acc / sqrt(acc) = nw to a few ulp. */
        const double ratio = dacc / nw;
        /*@ admit unfloored_m: m >= 0.5 * NTSMC_BOX_EPS_GUARD_LO; */
        /*@ admit ratio_below_norm: \is_finite(ratio) && ratio <= 2.0 * nw; */
        *slope_out = (2.0 * alpha / m) * ratio;
    }
    return nw;
}

NTSMC_EXPORT void ntsmc_act_zoh_accel(int n, double Ts, double t, const double eps[], const double deps[],
                                      const double target[], const double beta1[], const double beta2[],
                                      double alpha, double lambda, double eps_guard, double a[])
{
    double b[NTSMC_NMAX], c[NTSMC_NMAX];
    const double decay = exp(-lambda * (t + Ts));
    const double floor = eps_guard * eps_guard;
    const double inv = 2.0 / Ts;
    double lo = 0.0, hi = 0.0, m, rho, slope;
    int i, k;
    for (i = 0; i < n; i++) {
        b[i] = target[i] + inv * eps[i] + deps[i];
        c[i] = inv + beta1[i];
    }
    for (i = 0; i < n; i++) {
        const double bc = b[i] / c[i]; /* one value squared: >= 0 under the square root, to a reader and an analyser */
        hi = hi + bc * bc;
    }
    hi = sqrt(hi); /* ||eps'|| at rho = 0, the largest it can be: H(hi) >= 0 */
    m = hi;
    for (k = 0; k < NTSMC_ACT_ZOH_ITERATIONS; k++) {
        double h, nxt;
        if (!(hi - lo > 4e-16 * hi)) break;
        h = m - zoh_norm(n, m, decay, floor, alpha, b, c, beta2, &rho, &slope);
        if (h > 0.0)
            hi = m;
        else if (h < 0.0)
            lo = m;
        else
            break;
        slope = 1.0 - slope;
        nxt = slope > 0.0 ? m - h / slope : 0.5 * (lo + hi);
        m = (lo < nxt && nxt < hi) ? nxt : 0.5 * (lo + hi);
    }
    (void)zoh_norm(n, m, decay, floor, alpha, b, c, beta2, &rho, &slope);
    for (i = 0; i < n; i++) {
        const double p = eps[i] + Ts * deps[i];
        /* the part of s' free of a, rho at the landed error */
        const double drift = deps[i] + (beta1[i] + beta2[i] * rho) * p;
        a[i] = (inv / Ts) * ((target[i] - drift) / (c[i] + beta2[i] * rho));
    }
}
