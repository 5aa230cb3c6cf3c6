/* Plant FMU equations: doStep(t, H) integrates the arm (47) from t to t + H
 * with tau held, by n = ceil(H / h_max) classic RK4 steps of H / n (the
 * disturbance tau_d is evaluated at every stage time; its value at the last
 * stage time is kept for the next doStep, whose first stage often falls on the
 * same time). The terms (49) are switchable (friction, disturbance) and
 * scalable (friction_scale, disturbance_amplitude, disturbance_frequency; (49)
 * as printed by default). */
#include <limits.h>
#include <math.h>
#include <string.h>

#include "model.h"
#include "ntsmc_core.h"

/* H / h_max this close above an integer n still takes n steps, not n + 1:
 * h_max = H / n must give n steps despite rounding. */
#define SUBSTEP_SLACK 1e-12

#define VAR(vr, name, type, kind, field) [vr] = {name, type, kind, offsetof(ModelData, field), false}
#define REAL(vr, name, kind, field) VAR(vr, name, Float64Type, kind, field)

const ModelVariable *modelVariable(unsigned int vr)
{
    static const ModelVariable variables[N_VARIABLES] = {
        REAL(vr_time, "time", Independent, x[0]),
        REAL(vr_m1, "m1", TunableParameter, arm.m1),
        REAL(vr_m2, "m2", TunableParameter, arm.m2),
        REAL(vr_l1, "l1", TunableParameter, arm.l1),
        REAL(vr_l2, "l2", TunableParameter, arm.l2),
        REAL(vr_g, "g", TunableParameter, arm.g),
        VAR(vr_friction, "friction", BooleanType, FixedParameter, friction),
        VAR(vr_disturbance, "disturbance", BooleanType, FixedParameter, disturbance),
        REAL(vr_h_max, "h_max", TunableParameter, h_max),
        REAL(vr_tau_1, "tau[1]", Input, tau[0]),
        REAL(vr_tau_2, "tau[2]", Input, tau[1]),
        REAL(vr_q_1, "q[1]", ExactOutput, x[0]),
        REAL(vr_q_2, "q[2]", ExactOutput, x[1]),
        REAL(vr_qdot_1, "qdot[1]", ExactOutput, x[2]),
        REAL(vr_qdot_2, "qdot[2]", ExactOutput, x[3]),
        REAL(vr_friction_scale, "friction_scale", TunableParameter, friction_scale),
        REAL(vr_disturbance_amplitude, "disturbance_amplitude", TunableParameter, disturbance_amplitude),
        REAL(vr_disturbance_frequency, "disturbance_frequency", TunableParameter, disturbance_frequency),
    };
    return vr < N_VARIABLES ? &variables[vr] : NULL;
}

/* The (49) terms of the parameters. */
static ntsmc_terms49 terms(const ModelInstance *comp)
{
    ntsmc_terms49 e;
    e.friction = M(friction);
    e.disturbance = M(disturbance);
    e.friction_scale = M(friction_scale);
    e.disturbance_amplitude = M(disturbance_amplitude);
    e.disturbance_frequency = M(disturbance_frequency);
    return e;
}

void setStartValues(ModelInstance *comp)
{
    ntsmc_terms49 e;
    ntsmc_arm_params_default(&M(arm));
    ntsmc_terms49_default(&e);
    M(friction) = e.friction != 0;
    M(disturbance) = e.disturbance != 0;
    M(friction_scale) = e.friction_scale;
    M(disturbance_amplitude) = e.disturbance_amplitude;
    M(disturbance_frequency) = e.disturbance_frequency;
    M(h_max) = 1e-4;
    M(tau)[0] = M(tau)[1] = 0.0;
    M(x)[0] = 1.3; /* (51) */
    M(x)[1] = 0.3;
    M(x)[2] = 0.0;
    M(x)[3] = 0.0;
    M(memo).valid = 0;
}

Status checkParameters(ModelInstance *comp, const char *caller)
{
    char msg[256];
    if (ntsmc_arm_params_check(&M(arm), msg, sizeof msg) != 0) {
        logError(comp, "%s: parameter %s", caller, msg);
        return Error;
    }
    {
        const ntsmc_terms49 e = terms(comp);
        if (ntsmc_terms49_check(&e, msg, sizeof msg) != 0) {
            logError(comp, "%s: parameter %s", caller, msg);
            return Error;
        }
    }
    if (!(M(h_max) > 0.0)) {
        logError(comp, "%s: parameter h_max = %.17g is invalid: h_max must be finite and > 0 s", caller, M(h_max));
        return Error;
    }
    return OK;
}

Status calculateValues(ModelInstance *comp)
{
    (void)comp; /* the outputs are the state itself */
    return OK;
}

Status doModelStep(ModelInstance *comp, double t, double h)
{
    const double ratio = h / M(h_max) - SUBSTEP_SLACK;
    double x[2 * NTSMC_N];
    int n, i;

    if (!(ratio < (double)INT_MAX)) {
        logError(comp, "doStep: communicationStepSize / h_max = %g RK4 steps is too many", h / M(h_max));
        return Error;
    }
    n = ratio < 1.0 ? 1 : (int)ceil(ratio);
    memcpy(x, M(x), sizeof x);
    {
        const ntsmc_terms49 e = terms(comp);
        ntsmc_arm_rk4_memo(&M(arm), &e, t, h, n, M(tau), x, &M(memo));
    }
    for (i = 0; i < 2 * NTSMC_N; i++) {
        if (!isfinite(x[i])) { /* the step is refused and the state kept */
            logError(comp, "doStep: the arm state became non-finite integrating from t = %.17g s over %g s with "
                     "tau = (%g, %g)", t, h, M(tau)[0], M(tau)[1]);
            return Error;
        }
    }
    memcpy(M(x), x, sizeof x);
    return OK;
}
