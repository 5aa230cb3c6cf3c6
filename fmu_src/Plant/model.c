/* Plant FMU equations: doStep(t, H) integrates the arm (47) from t to t + H
 * with tau held, by n = ceil(H / h_max) classic RK4 steps of H / n (the
 * disturbance tau_d is evaluated at every stage time; its value at the last
 * stage time is kept for the next doStep, whose first stage often falls on the
 * same time). The terms (49) are switchable (friction, disturbance) and
 * scalable (friction_scale, disturbance_amplitude, disturbance_frequency; (49)
 * as printed by default). */
#include <string.h>

#include "model.h"
#include "ntsmc_core.h"
#include "plant_step.h"

const ModelVariable *modelVariable(unsigned int vr)
{
    static const ModelVariable variables[N_VARIABLES] = {MODEL_VARIABLE_ENTRIES(PLANT_VARIABLES)};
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
    const ntsmc_terms49 e = terms(comp);
    int rc = ntsmc_arm_params_check(&M(arm), msg, sizeof msg);
    if (rc == 0) rc = ntsmc_terms49_check(&e, msg, sizeof msg);
    return plantCheck(comp, caller, rc, msg, M(h_max));
}

Status calculateValues(ModelInstance *comp)
{
    (void)comp; /* the outputs are the state itself */
    return OK;
}

Status doModelStep(ModelInstance *comp, double t, double h)
{
    const ntsmc_terms49 e = terms(comp);
    double x[2 * NTSMC_N];
    int n;

    if (plantSubsteps(comp, h, M(h_max), &n) != OK) return Error;
    memcpy(x, M(x), sizeof x);
    ntsmc_arm_rk4_memo(&M(arm), &e, t, h, n, M(tau), x, &M(memo));
    if (!plantFinite(x, 2 * NTSMC_N)) { /* the step is refused and the state kept */
        logError(comp, "doStep: the arm state became non-finite integrating from t = %.17g s over %g s with "
                 "tau = (%g, %g)", t, h, M(tau)[0], M(tau)[1]);
        return Error;
    }
    memcpy(M(x), x, sizeof x);
    return OK;
}
