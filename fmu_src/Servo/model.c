/* Servo FMU equations: doStep(t, H) integrates the servo from t to t + H with
 * the motor torque held, by n = ceil(H / h_max) classic RK4 steps of H / n
 * (ntsmc_servo_rk4). The outputs M0, h0 are the nominal model at the current
 * state (ntsmc_servo_nominal), for a controller's use_external_model. */
#include <math.h>
#include <string.h>

#include "model.h"
#include "ntsmc_plants.h"
#include "plant_step.h"

const ModelVariable *modelVariable(unsigned int vr)
{
    static const ModelVariable variables[N_VARIABLES] = {MODEL_VARIABLE_ENTRIES(SERVO_VARIABLES)};
    return vr < N_VARIABLES ? &variables[vr] : NULL;
}

void setStartValues(ModelInstance *comp)
{
    ntsmc_servo_params_default(&M(servo));
    M(friction) = true;
    M(h_max) = 1e-4;
    M(tau) = 0.0;
    M(x)[0] = 0.3; /* ntsmc.registry MODELS["servo"].q0 */
    M(x)[1] = 0.0;
    ntsmc_servo_nominal(&M(servo), M(x)[0], M(x)[1], &M(M0), &M(h0));
}

Status checkParameters(ModelInstance *comp, const char *caller)
{
    char msg[256];
    const int rc = ntsmc_servo_params_check(&M(servo), msg, sizeof msg);
    return plantCheck(comp, caller, rc, msg, M(h_max));
}

Status calculateValues(ModelInstance *comp)
{
    ntsmc_servo_nominal(&M(servo), M(x)[0], M(x)[1], &M(M0), &M(h0));
    if (!isfinite(M(M0)) || !isfinite(M(h0))) {
        logError(comp, "the nominal model at q = %g, qdot = %g is not finite", M(x)[0], M(x)[1]);
        return Error;
    }
    return OK;
}

Status doModelStep(ModelInstance *comp, double t, double h)
{
    double x[2];
    int n;
    (void)t; /* the servo is time-invariant */
    if (plantSubsteps(comp, h, M(h_max), &n) != OK) return Error;
    memcpy(x, M(x), sizeof x);
    ntsmc_servo_rk4(&M(servo), M(friction), h, n, M(tau), x);
    if (!plantFinite(x, 2)) { /* the step is refused and the state kept */
        logError(comp, "doStep: the servo state became non-finite integrating from t = %.17g s over %g s with "
                 "tau = %g", t, h, M(tau));
        return Error;
    }
    memcpy(M(x), x, sizeof x);
    return OK;
}
