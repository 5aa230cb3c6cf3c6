/* Chain FMU equations: doStep(t, H) integrates the chain from t to t + H with
 * the torques held, by n = ceil(H / h_max) classic RK4 steps of H / n
 * (ntsmc_chain_rk4). The outputs M0 (row-major) and h0 = C0 + G0 are the
 * nominal model at the current state (ntsmc_chain_terms, without the friction),
 * for a controller's use_external_model. */
#include <math.h>
#include <string.h>

#include "model.h"
#include "ntsmc_plants.h"
#include "plant_step.h"

#define NMAX NTSMC_PLANT_N_MAX

const ModelVariable *modelVariable(unsigned int vr)
{
    static const ModelVariable variables[N_VARIABLES] = {MODEL_VARIABLE_ENTRIES(CHAIN_VARIABLES)};
    return vr < N_VARIABLES ? &variables[vr] : NULL;
}

static void nominal(ModelInstance *comp)
{
    double M[NMAX * NMAX], C[NMAX], G[NMAX];
    int i, j;
    ntsmc_chain_terms(&M(chain), M(q), M(qdot), M, C, G);
    for (i = 0; i < CHAIN_N; i++) {
        M(h0)[i] = C[i] + G[i];
        for (j = 0; j < CHAIN_N; j++) M(M0)[i][j] = M[i * CHAIN_N + j];
    }
}

void setStartValues(ModelInstance *comp)
{
    int i;
    memset(&comp->modelData, 0, sizeof comp->modelData);
    ntsmc_chain_params_default(&M(chain), CHAIN_N);
    M(friction) = true;
    M(h_max) = 1e-4;
    for (i = 0; i < CHAIN_N; i++) { /* ntsmc.registry's chain<n> scenario: q_d(0) + 0.2 rad */
        M(q)[i] = (i == 0 ? 1.0 : 0.5) + 0.2;
        M(qdot)[i] = 0.0;
        M(tau)[i] = 0.0;
    }
    nominal(comp);
}

Status checkParameters(ModelInstance *comp, const char *caller)
{
    char msg[256];
    const int rc = ntsmc_chain_params_check(&M(chain), msg, sizeof msg);
    return plantCheck(comp, caller, rc, msg, M(h_max));
}

Status calculateValues(ModelInstance *comp)
{
    int i, j;
    nominal(comp);
    for (i = 0; i < CHAIN_N; i++) {
        int ok = isfinite(M(h0)[i]);
        for (j = 0; j < CHAIN_N; j++) ok = ok && isfinite(M(M0)[i][j]);
        if (!ok) {
            logError(comp, "the nominal model at the current state is not finite (row %d)", i + 1);
            return Error;
        }
    }
    return OK;
}

Status doModelStep(ModelInstance *comp, double t, double h)
{
    double x[2 * CHAIN_N];
    int n;
    if (plantSubsteps(comp, h, M(h_max), &n) != OK) return Error;
    memcpy(x, M(q), CHAIN_N * sizeof x[0]);
    memcpy(x + CHAIN_N, M(qdot), CHAIN_N * sizeof x[0]);
    if (ntsmc_chain_rk4(&M(chain), M(friction), h, n, M(tau), x) != 0) {
        logError(comp, "doStep: the inertia matrix lost positive definiteness integrating from t = %.17g s over %g s",
                 t, h);
        return Error;
    }
    if (!plantFinite(x, 2 * CHAIN_N)) { /* the step is refused and the state kept */
        logError(comp, "doStep: the chain state became non-finite integrating from t = %.17g s over %g s", t, h);
        return Error;
    }
    memcpy(M(q), x, CHAIN_N * sizeof x[0]);
    memcpy(M(qdot), x + CHAIN_N, CHAIN_N * sizeof x[0]);
    return OK;
}
