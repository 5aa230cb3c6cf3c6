/* ntsmc actuator: saturation (S1), shortfall (S2), box (S3), conditioned
 * integrator (S4), implicit super-twisting (I1)-(I4) and implicit sign (P1).
 * docs/equations.md, "Actuator limits", "Implicit discretisation". The order
 * of the floating-point operations is that of ntsmc/actuator.py. */
#include "ntsmc_actuator.h"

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

NTSMC_EXPORT void ntsmc_act_saturate(int n, const double tau_max[], const double u[], double tau[])
{
    int i;
    for (i = 0; i < n; i++) {
        const double t = tau_max[i], v = u[i];
        tau[i] = v > t ? t : (v < -t ? -t : v);
    }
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
            if (isinf(tau_max[j])) {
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
        const double v = z[i] + st;
        z[i] = v > Z[i] ? Z[i] : (v < -Z[i] ? -Z[i] : v);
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
