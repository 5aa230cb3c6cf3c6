/* Servo FMU equations: doStep(t, H) integrates the servo from t to t + H with
 * the motor torque held, by n = ceil(H / h_max) classic RK4 steps of H / n
 * (ntsmc_servo_rk4). The outputs M0, h0 are the nominal model at the current
 * state (ntsmc_servo_nominal), for a controller's use_external_model. */
#include <limits.h>
#include <math.h>
#include <string.h>

#include "model.h"
#include "ntsmc_plants.h"

/* H / h_max this close above an integer n still takes n steps, not n + 1 (as the Plant FMU) */
#define SUBSTEP_SLACK 1e-12

#define VAR(vr, name, type, kind, field) [vr] = {name, type, kind, offsetof(ModelData, field), false}
#define REAL(vr, name, kind, field) VAR(vr, name, Float64Type, kind, field)

const ModelVariable *modelVariable(unsigned int vr)
{
    static const ModelVariable variables[N_VARIABLES] = {
        REAL(vr_time, "time", Independent, x[0]),
        REAL(vr_J_m, "J_m", TunableParameter, servo.J_m),
        REAL(vr_N, "N", TunableParameter, servo.N),
        REAL(vr_J_l, "J_l", TunableParameter, servo.J_l),
        REAL(vr_b, "b", TunableParameter, servo.b),
        REAL(vr_tau_c, "tau_c", TunableParameter, servo.tau_c),
        REAL(vr_v_s, "v_s", TunableParameter, servo.v_s),
        REAL(vr_m_l, "m_l", TunableParameter, servo.m_l),
        REAL(vr_r, "r", TunableParameter, servo.r),
        REAL(vr_g, "g", TunableParameter, servo.g),
        VAR(vr_friction, "friction", BooleanType, FixedParameter, friction),
        REAL(vr_h_max, "h_max", TunableParameter, h_max),
        REAL(vr_tau_1, "tau[1]", Input, tau),
        REAL(vr_q_1, "q[1]", ExactOutput, x[0]),
        REAL(vr_qdot_1, "qdot[1]", ExactOutput, x[1]),
        REAL(vr_M0_11, "M0[1,1]", CalculatedOutput, M0),
        REAL(vr_h0_1, "h0[1]", CalculatedOutput, h0),
    };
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
    if (ntsmc_servo_params_check(&M(servo), msg, sizeof msg) != 0) {
        logError(comp, "%s: parameter %s", caller, msg);
        return Error;
    }
    if (!(M(h_max) > 0.0)) {
        logError(comp, "%s: parameter h_max = %.17g is invalid: h_max must be finite and > 0 s", caller, M(h_max));
        return Error;
    }
    return OK;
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
    const double ratio = h / M(h_max) - SUBSTEP_SLACK;
    double x[2];
    int n;
    (void)t; /* the servo is time-invariant */
    if (!(ratio < (double)INT_MAX)) {
        logError(comp, "doStep: communicationStepSize / h_max = %g RK4 steps is too many", h / M(h_max));
        return Error;
    }
    n = ratio < 1.0 ? 1 : (int)ceil(ratio);
    memcpy(x, M(x), sizeof x);
    ntsmc_servo_rk4(&M(servo), M(friction), h, n, M(tau), x);
    if (!isfinite(x[0]) || !isfinite(x[1])) { /* the step is refused and the state kept */
        logError(comp, "doStep: the servo state became non-finite integrating from t = %.17g s over %g s with "
                 "tau = %g", t, h, M(tau));
        return Error;
    }
    memcpy(M(x), x, sizeof x);
    return OK;
}
