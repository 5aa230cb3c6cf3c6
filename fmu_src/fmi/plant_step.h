/* What the plant FMUs (Plant/, Servo/, Chain/) share: a doStep(t, H) that integrates by
 * n = ceil(H / h_max) classic RK4 steps of H / n with the inputs held, the check of h_max, and the
 * refusal of a parameter the core's check names. Included by their model.c after model.h. */
#ifndef NTSMC_PLANT_STEP_H
#define NTSMC_PLANT_STEP_H

#include <limits.h>
#include <math.h>
#include <stdbool.h>

#include "model.h"

/* H / h_max this close above an integer n still takes n steps, not n + 1: h_max = H / n must give n
 * steps despite rounding. */
#define SUBSTEP_SLACK 1e-12

/* The RK4 step count of a communication step h: ceil(h / h_max - SUBSTEP_SLACK), at least 1; refused
 * (logged) if it does not fit an int. */
static Status plantSubsteps(ModelInstance *comp, double h, double h_max, int *n)
{
    const double ratio = h / h_max - SUBSTEP_SLACK;
    if (!(ratio < (double)INT_MAX)) {
        logError(comp, "doStep: communicationStepSize / h_max = %g RK4 steps is too many", h / h_max);
        return Error;
    }
    *n = ratio < 1.0 ? 1 : (int)ceil(ratio);
    return OK;
}

/* The checks of a plant's parameters: rc and msg those of the core's check (0, or the parameter and
 * its allowed range), then h_max, the largest RK4 step. */
static Status plantCheck(ModelInstance *comp, const char *caller, int rc, const char *msg, double h_max)
{
    if (rc != 0) {
        logError(comp, "%s: parameter %s", caller, msg);
        return Error;
    }
    if (!(h_max > 0.0)) {
        logError(comp, "%s: parameter h_max = %.17g is invalid: h_max must be finite and > 0 s", caller, h_max);
        return Error;
    }
    return OK;
}

/* Whether the n doubles of x are finite (a step that leaves a non-finite state is refused). */
static bool plantFinite(const double x[], int n)
{
    int i;
    for (i = 0; i < n; i++)
        if (!isfinite(x[i])) return false;
    return true;
}

#endif
