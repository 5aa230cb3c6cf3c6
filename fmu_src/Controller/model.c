/* Controller FMU equations: at each communication point t_k the outputs tau,
 * s, e, edot are computed from the inputs set at t_k (direct feedthrough, no
 * delay) and z is the ST integral state z_k; doStep(t_k, h) advances
 * z_{k+1} = z_k - h k2 sign(s_k) (forward Euler of (30)), or with a torque limit
 * or the implicit discretisation the state update of ntsmc_control_step
 * (docs/equations.md, "Actuator limits", "Implicit discretisation"). The
 * communication step is the controller's sample time Ts.
 *
 * The outputs are computed when they are read (or when doStep needs s_k), not
 * at every doStep: they depend on the inputs at the new time, which the master
 * sets after the step, so a value computed in doStep would be thrown away.
 *
 * Time in the surface (3) is the time since the start of the experiment: the
 * terminal term e^(-lambda t) decays from the moment the controller is
 * switched on, as in the paper's analysis, whatever the master's start time.
 * The built-in reference (50) is a signal of the master's time.
 *
 * Stale measurement (compensate_delay, docs/equations.md "Stale measurement"): a
 * master that steps every FMU and then exchanges (Jacobi) reads tau at t_k
 * while q, qdot still hold the values of t_k-1. The FMU tells this from the
 * inputs it holds: q, qdot set since the last doStep are fresh (so are those
 * before the first doStep); otherwise they are stale. With compensate_delay,
 * each doStep predicts (q, qdot) at its end from the measurement it holds, by
 * one RK4 step of the nominal model with the held torque, and adds a
 * correction from its last residuals (measured minus predicted at the fresh
 * measurements, NTSMC_DELAY_HISTORY of them, the one of the nearest torque);
 * the law then uses that estimate while the inputs are
 * stale. The implicit discretisation predicts s one sample ahead with the
 * torque it computes, so it always predicts (q, qdot) on a stale measurement,
 * whatever compensate_delay says: without the estimate its residual (I5) would
 * feed the delay back and the loop would diverge (docs/equations.md, "Stale
 * measurement"). The held torque is what the master handed the plant: the last torque
 * computed from a stale measurement since the last doStep (a Jacobi master
 * transmits the outputs it reads before it sets the inputs), else the last one
 * computed (a Gauss-Seidel master reads tau after setting q, qdot). Detection
 * is of a set, not of a change: a master that sets unchanged values sets a
 * fresh measurement. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "model.h"
#include "ntsmc_core.h"
#include "ntsmc_linalg.h"

#if defined(MODEL_HAS_ARRAYS)
#define ARRAY_LAYOUT 1
#else
#define ARRAY_LAYOUT 0
#endif

#define LN NTSMC_LAYOUT_N

const ModelVariable *modelVariable(unsigned int vr)
{
    static const ModelVariable variables[N_VARIABLES] = {
        MODEL_VARIABLE_ENTRIES(CONTROLLER_VARIABLES)
#if ARRAY_LAYOUT
        VT_S(n, Int32Type, StructuralParameter, n)
#endif
    };
    return vr < N_VARIABLES ? &variables[vr] : NULL;
}

#if ARRAY_LAYOUT
/* ---- the array layout (FMI 3.0): value reference -> elements -------------- */

enum { SHAPE_SCALAR, SHAPE_VECTOR, SHAPE_MATRIX };
#define K_S(name, type, kind, field) SHAPE_SCALAR,
#define K_V(name, kind, field) SHAPE_VECTOR,
#define K_M(name, kind, field) SHAPE_MATRIX,

/* The value references of modelDescription.xml: those of CONTROLLER_VARIABLES in
 * order, then n. */
bool modelArrayElements(const ModelInstance *comp, unsigned int vr, unsigned int elements[], size_t *count)
{
    static const unsigned char shapes[] = {CONTROLLER_VARIABLES(K_S, K_V, K_M) SHAPE_SCALAR};
    const unsigned int nShapes = (unsigned int)(sizeof shapes / sizeof shapes[0]);
    const int32_t nj = comp->modelData.n;
    unsigned int first = 0, k, i, j, n;
    if (vr >= nShapes) return false;
    if (vr == nShapes - 1) { /* n */
        elements[0] = vr_n_element;
        *count = 1;
        return true;
    }
    if (nj < 1 || nj > NTSMC_NMAX) return false; /* only from a corrupt state: never indexed */
    n = (unsigned int)nj;
    for (k = 0; k < vr; k++)
        first += shapes[k] == SHAPE_SCALAR ? 1u
                 : shapes[k] == SHAPE_VECTOR ? (unsigned int)NTSMC_NMAX
                                             : (unsigned int)(NTSMC_NMAX * NTSMC_NMAX);
    switch (shapes[vr]) {
    case SHAPE_SCALAR:
        elements[0] = first;
        *count = 1;
        break;
    case SHAPE_VECTOR:
        for (i = 0; i < n; i++) elements[i] = first + i;
        *count = n;
        break;
    default:
        for (i = 0; i < n; i++)
            for (j = 0; j < n; j++) elements[i * n + j] = first + i * NTSMC_NMAX + j;
        *count = (size_t)n * n;
        break;
    }
    return true;
}

bool modelStructureValid(ModelInstance *comp, const char *caller)
{
    if (M(n) >= 1 && M(n) <= NTSMC_NMAX) return true;
    logError(comp, "%s: structural parameter n = %d is invalid: the joint count n must be an integer in 1..%d",
             caller, (int)M(n), NTSMC_NMAX);
    return false;
}
#endif

void setStartValues(ModelInstance *comp)
{
    int i;
    M(n) = ARRAY_LAYOUT ? 2 : NTSMC_LAYOUT_N;
    M(law) = NTSMC_LAW_ST_NTSMC;
    M(use_external_reference) = false;
    /* the built-in arm is the two-joint model: the other scalar layouts use M0, h0 */
    M(use_external_model) = NTSMC_LAYOUT_N != 2 && !ARRAY_LAYOUT;
    ntsmc_law_params_default(&M(params));
    ntsmc_reference_default(&M(ref));
    ntsmc_arm_params_default(&M(nominal));
    for (i = 0; i < NTSMC_NMAX; i++) {
        M(q)[i] = M(qdot)[i] = 0.0;
        M(q_d)[i] = M(qdot_d)[i] = M(qddot_d)[i] = 0.0;
        M(h0)[i] = 0.0;
        M(tau)[i] = M(s)[i] = M(e)[i] = M(edot)[i] = 0.0;
    }
    /* identity: a valid nominal inertia until the master sets one */
    for (i = 0; i < NTSMC_NMAX * NTSMC_NMAX; i++) M(M0)[i] = (i % (NTSMC_NMAX + 1) == 0) ? 1.0 : 0.0;
    M(params).n = M(ref).n = M(n);
    for (i = 0; i < NTSMC_ACT_STATE_LEN(NTSMC_NMAX); i++) M(state)[i] = 0.0; /* z(0) = 0, no prediction */
    M(Ts) = 1e-4;
    M(compensate_delay) = false;
    memset(&M(delay), 0, sizeof M(delay));
    M(delay).measurementSet = true; /* before the first doStep the inputs are the measurement of the start */
}

#if defined(MODEL_HAS_CLOCK)
double modelClockInterval(const ModelInstance *comp)
{
    return comp->modelData.Ts; /* the sample time of the law, a fixed parameter checked > 0 */
}
#endif

void inputSet(ModelInstance *comp, const ModelVariable *v)
{
    /* q or qdot, in any layout: the variable's field lies inside ModelData's q or qdot */
    if (v->offset >= offsetof(ModelData, q) && v->offset < offsetof(ModelData, q) + sizeof M(q))
        M(delay).measurementSet = true;
    if (v->offset >= offsetof(ModelData, qdot) && v->offset < offsetof(ModelData, qdot) + sizeof M(qdot))
        M(delay).measurementSet = true;
}
/* 1 if each doStep predicts (q, qdot) for the stale measurement of the next communication point:
 * with compensate_delay, and always with the implicit discretisation (its residual (I5) needs the
 * plant state of the sample it predicted). */
static bool predicting(const ModelData *m)
{
    return m->compensate_delay || m->params.discretisation == NTSMC_DISC_IMPLICIT;
}

/* The (q, qdot) the law uses at comp->time: the inputs, or, when predicting while they are stale
 * (not set since the last doStep), the prediction of the last doStep plus its correction. */
static void measurement(ModelInstance *comp, double q[NTSMC_NMAX], double qdot[NTSMC_NMAX])
{
    int i;
    const DelayState *d = &M(delay);
    if (predicting(&comp->modelData) && !d->measurementSet && d->predValid) {
        for (i = 0; i < M(n); i++) {
            q[i] = d->xPred[i] + d->correction[i];
            qdot[i] = d->xPred[M(n) + i] + d->correction[M(n) + i];
        }
    } else {
        memcpy(q, M(q), sizeof M(q));
        memcpy(qdot, M(qdot), sizeof M(qdot));
    }
}

/* The name of the first parameter inside `block` (a struct of ModelData at
 * offset `base`) that the core's check `check` refuses when only it differs
 * from the defaults in `defaults`. Lets the message carry the FMI name
 * ("beta1[1]") where the core names the struct field. */
static const ModelVariable *culprit(ModelInstance *comp, size_t base, size_t size, const void *defaults,
                                    int (*check)(const void *, char *, size_t), char *msg, size_t len)
{
    unsigned char trial[sizeof(ntsmc_law_params) > sizeof(ntsmc_arm_params) ? sizeof(ntsmc_law_params)
                                                                               : sizeof(ntsmc_arm_params)];
    char why[256]; /* a trial that passes clears its message: msg keeps the core's until one fails */
    unsigned int vr;
    for (vr = 0; vr < N_VARIABLES; vr++) {
        const ModelVariable *v = modelVariable(vr);
        if (v->type != Float64Type || v->kind != TunableParameter || v->offset < base || v->offset >= base + size)
            continue;
        memcpy(trial, defaults, size);
        memcpy(trial + (v->offset - base), (const char *)&comp->modelData + v->offset, sizeof(double));
        if (check(trial, why, sizeof why) != 0) {
            snprintf(msg, len, "%s", why);
            return v;
        }
    }
    return NULL;
}

static int checkLaw(const void *p, char *msg, size_t len)
{
    return ntsmc_law_params_check((const ntsmc_law_params *)p, msg, len);
}

static int checkArm(const void *p, char *msg, size_t len)
{
    return ntsmc_arm_params_check((const ntsmc_arm_params *)p, msg, len);
}

/* Logs "<caller>: <name> = <value> is invalid: <range>" from the core's message. */
static Status refuse(ModelInstance *comp, const char *caller, const ModelVariable *v, const char *msg)
{
    const char *range = strstr(msg, "is invalid: ");
    if (v && range)
        logError(comp, "%s: parameter %s = %.17g is invalid: %s", caller, v->name,
                 *(const double *)((const char *)&comp->modelData + v->offset), range + strlen("is invalid: "));
    else
        logError(comp, "%s: invalid parameter: %s", caller, msg);
    return Error;
}

Status checkParameters(ModelInstance *comp, const char *caller)
{
    char msg[256];
    if (M(n) < 1 || M(n) > NTSMC_NMAX) {
        logError(comp, "%s: parameter n = %d is invalid: the joint count n must be an integer in 1..%d", caller,
                 (int)M(n), NTSMC_NMAX);
        return Error;
    }
    M(params).n = M(ref).n = M(n);
    if (M(law) < NTSMC_LAW_ST_NTSMC || M(law) > NTSMC_LAW_C_TSMC) {
        logError(comp, "%s: parameter law = %d is invalid: law must be an integer in 0..4 (0 ST-NTSMC, "
                 "1 NTSMC sign, 2 NTSMC sat, 3 NTSMC smooth, 4 C-TSMC)", caller, (int)M(law));
        return Error;
    }
    if (!M(use_external_model) && M(n) != NTSMC_N) {
        logError(comp, "%s: use_external_model = false is refused for n = %d joints: the built-in nominal model "
                 "is the two-link arm (48), n = %d; set use_external_model = true and feed M0 and h0",
                 caller, (int)M(n), NTSMC_N);
        return Error;
    }
    M(params).law = (ntsmc_law)M(law);
    if (ntsmc_law_params_check(&M(params), msg, sizeof msg) != 0) {
        ntsmc_law_params defaults;
        ntsmc_law_params_default(&defaults);
        defaults.law = M(params).law;
        defaults.n = M(params).n;
        return refuse(comp, caller,
                      culprit(comp, offsetof(ModelData, params), sizeof defaults, &defaults, checkLaw, msg,
                              sizeof msg),
                      msg);
    }
    if (ntsmc_arm_params_check(&M(nominal), msg, sizeof msg) != 0) {
        ntsmc_arm_params defaults;
        ntsmc_arm_params_default(&defaults);
        return refuse(comp, caller,
                      culprit(comp, offsetof(ModelData, nominal), sizeof defaults, &defaults, checkArm, msg,
                              sizeof msg),
                      msg);
    }
    if (!(M(Ts) > 0.0) || !isfinite(M(Ts))) {
        logError(comp, "%s: parameter Ts = %.17g is invalid: Ts must be finite and > 0 s", caller, M(Ts));
        return Error;
    }
    if (!(M(ref).omega >= 0.0)) {
        logError(comp, "%s: parameter omega = %.17g is invalid: omega must be finite and >= 0 rad/s", caller,
                 M(ref).omega);
        return Error;
    }
    return OK;
}

/* The reference at comp->time (built in or from the inputs). */
static void referenceAt(ModelInstance *comp, double qd[], double vd[], double ad[])
{
    int i;
    if (M(use_external_reference)) {
        for (i = 0; i < M(n); i++) {
            qd[i] = M(q_d)[i];
            vd[i] = M(qdot_d)[i];
            ad[i] = M(qddot_d)[i];
        }
    } else {
        ntsmc_reference_eval(&M(ref), comp->time, qd, vd, ad);
    }
}

/* The nominal M0 (n x n, row-major) and h0 = C0 + G0 at the measurement q, qdot: from the
 * inputs M0, h0, or the built-in arm (n = 2, checkParameters). */
static void nominalAt(ModelInstance *comp, const double q[], const double qdot[], double M0[], double h0[])
{
    const int n = M(n);
    int i, j;
    if (M(use_external_model)) {
        for (i = 0; i < n; i++) {
            for (j = 0; j < n; j++) M0[i * n + j] = M(M0)[i * NTSMC_NMAX + j];
            h0[i] = M(h0)[i];
        }
    } else {
        double C0[NTSMC_N], G0[NTSMC_N];
        ntsmc_arm_terms(&M(nominal), q, qdot, M0, C0, G0);
        for (i = 0; i < NTSMC_N; i++) h0[i] = C0[i] + G0[i];
    }
}

Status calculateValues(ModelInstance *comp)
{
    const double t = comp->time;
    const int n = M(n);
    double qd[NTSMC_NMAX], vd[NTSMC_NMAX], ad[NTSMC_NMAX], M0[NTSMC_NMAX * NTSMC_NMAX], h0[NTSMC_NMAX];
    double u[NTSMC_NMAX], s[NTSMC_NMAX], e[NTSMC_NMAX], ed[NTSMC_NMAX], q[NTSMC_NMAX], qdot[NTSMC_NMAX];
    int i;

    measurement(comp, q, qdot);
    referenceAt(comp, qd, vd, ad);
    nominalAt(comp, q, qdot, M0, h0);
    if (ntsmc_control_step(&M(params), M(Ts), elapsedTime(comp), q, qdot, qd, vd, ad, M0, h0, M(state), u, s,
                           NULL) != 0) {
        char msg[320];
        ntsmc_nominal_check(n, M0, msg, sizeof msg);
        logError(comp, "at t = %.17g s %s: tau is not defined", t, msg);
        return Error;
    }
    for (i = 0; i < n; i++) {
        e[i] = q[i] - qd[i];
        ed[i] = qdot[i] - vd[i];
        if (!isfinite(u[i]) || !isfinite(s[i]) || !isfinite(e[i]) || !isfinite(ed[i])) {
            /* e.g. inputs so large that the law overflows: keep the last finite outputs */
            logError(comp, "at t = %.17g s the law gives a non-finite output (tau[%d] = %g, s[%d] = %g) for "
                     "q[%d] = %g, qdot[%d] = %g", t, i + 1, u[i], i + 1, s[i], i + 1, q[i], i + 1, qdot[i]);
            return Error;
        }
    }
    memcpy(M(tau), u, (size_t)n * sizeof u[0]);
    memcpy(M(s), s, (size_t)n * sizeof s[0]);
    memcpy(M(e), e, (size_t)n * sizeof e[0]);
    memcpy(M(edot), ed, (size_t)n * sizeof ed[0]);
    if (!M(delay).measurementSet) { /* a Jacobi master hands the plant what it reads before it sets q, qdot */
        memcpy(M(delay).tauHeld, u, (size_t)n * sizeof u[0]);
        M(delay).tauFromStale = true;
    } else if (!M(delay).tauFromStale) { /* a Gauss-Seidel master reads tau after setting them */
        memcpy(M(delay).tauHeld, u, (size_t)n * sizeof u[0]);
    }
    return OK;
}

/* x = (q, qdot) advanced over h by the nominal model with tau held: one classic RK4 step of the
 * built-in arm (48) without (49), or, with use_external_model, the exact step under the constant
 * acceleration M0^-1 (tau - h0) of the inputs M0, h0, solved as the law solves M0^-1 h0 (one rule
 * for M0 in both, ntsmc_linalg.h). Returns 0, or -1 (logged, x untouched) if M0 is refused or the arm's M
 * is singular to working precision at a stage (ntsmc_arm_rk4's guard). */
static int nominalStep(ModelInstance *comp, double t, double h, const double tau[NTSMC_NMAX],
                       double x[2 * NTSMC_NMAX])
{
    int i;
    if (!M(use_external_model)) {
        ntsmc_terms49 none;
        ntsmc_terms49_default(&none);
        none.friction = 0;
        none.disturbance = 0;
        if (ntsmc_arm_rk4(&M(nominal), &none, t, h, 1, tau, x) != 0) {
            const ntsmc_arm_params *a = &M(nominal);
            logError(comp, "doStep: at t = %.17g s the built-in nominal arm's inertia M (48) is singular to working "
                     "precision at a stage of the prediction (det M below half of l1^2 l2^2 m2 m1 = %g for m1 = %g, "
                     "m2 = %g, l1 = %g, l2 = %g): q, qdot cannot be predicted", t,
                     (a->l1 * a->l1) * (a->l2 * a->l2) * (a->m2 * a->m1), a->m1, a->m2, a->l1, a->l2);
            return -1;
        }
        return 0;
    }
    {
        const int n = M(n);
        double M0[NTSMC_NMAX * NTSMC_NMAX], rhs[NTSMC_NMAX], a[NTSMC_NMAX];
        int c, bi = 0, bj = 0, why;
        for (i = 0; i < n; i++) {
            for (c = 0; c < n; c++) M0[i * n + c] = M(M0)[i * NTSMC_NMAX + c];
            rhs[i] = tau[i] - M(h0)[i];
        }
        why = ntsmc_la_nominal_solve(n, M0, rhs, a, &bi, &bj);
        if (why != NTSMC_LA_OK) {
            char msg[320];
            ntsmc_la_message(n, M0, why, bi, bj, "the nominal inertia", "M0", msg, sizeof msg);
            logError(comp, "doStep: at t = %.17g s %s: q, qdot cannot be predicted", t, msg);
            return -1;
        }
        for (i = 0; i < n; i++) {
            x[i] += h * x[n + i] + 0.5 * h * h * a[i];
            x[n + i] += h * a[i];
        }
    }
    return 0;
}

/* The correction the estimate adds to the prediction made with torque tau: the measured residual whose
 * torque is nearest tau, |tau - tau_j|^2 weighted by 1 + j for the j-th newest (docs/equations.md): the
 * newest for a torque that moves on smoothly, the one of the last sample with the same torque level for
 * one that switches (sign laws' chattering), under which the torque-dependent part of the newest residual,
 * an inertia mismatch, would otherwise be carried to the other level; the newest of equal weights. The
 * preconditions of the absence-of-run-time-errors proof (fmu_src/tests/eva_delay.c, ntsmc_contracts.h): */
/*@ requires 1 <= n <= NTSMC_NMAX && 0 <= d->nResiduals <= NTSMC_DELAY_HISTORY;
    requires inputs_in_box(tau, n);
    requires inputs_in_box(&d->tauRes[0][0], NTSMC_DELAY_HISTORY * NTSMC_NMAX);
    requires inputs_in_box(&d->residual[0][0], NTSMC_DELAY_HISTORY * 2 * NTSMC_NMAX); */
static void correctionFor(DelayState *d, int n, const double tau[NTSMC_NMAX])
{
    double nearest = 0.0;
    int i, j, pick = 0;
    if (d->nResiduals == 0) {
        for (i = 0; i < 2 * n; i++) d->correction[i] = 0.0;
        return;
    }
    for (j = 0; j < d->nResiduals; j++) {
        double dist = 0.0;
        for (i = 0; i < n; i++) {
            const double e = tau[i] - d->tauRes[j][i];
            dist += e * e;
        }
        dist *= 1.0 + j;
        if (j == 0 || dist < nearest) {
            nearest = dist;
            pick = j;
        }
    }
    for (i = 0; i < 2 * n; i++) d->correction[i] = d->residual[pick][i];
}

/* The compensation state after a doStep from t over h (predicting): the residual of the last
 * prediction enters the history when the inputs are fresh (and the last prediction spanned the same
 * step), and the new prediction starts from the inputs, or, when they are stale, from the estimate. */
static Status predict(ModelInstance *comp, double t, double h, DelayState *next)
{
    const DelayState *d = &M(delay);
    const int n = M(n);
    double x[2 * NTSMC_NMAX] = {0.0}; /* every element defined: the whole array enters the FMU state */
    int i;
    *next = *d;
    if (d->measurementSet) {
        memcpy(x, M(q), (size_t)n * sizeof x[0]);
        memcpy(x + n, M(qdot), (size_t)n * sizeof x[0]);
        if (d->predValid && fabs(h - d->hPred) <= 1e-6 * h) {
            memcpy(next->residual[1], d->residual[0], sizeof d->residual - sizeof d->residual[0]);
            memcpy(next->tauRes[1], d->tauRes[0], sizeof d->tauRes - sizeof d->tauRes[0]);
            for (i = 0; i < 2 * n; i++) next->residual[0][i] = x[i] - d->xPred[i];
            memcpy(next->tauRes[0], d->tauPred, sizeof d->tauPred);
            next->nResiduals = d->nResiduals < NTSMC_DELAY_HISTORY ? d->nResiduals + 1 : NTSMC_DELAY_HISTORY;
        } else {
            next->nResiduals = 0;
        }
    } else {
        measurement(comp, x, x + n);
    }
    if (nominalStep(comp, t, h, d->tauHeld, x) != 0) return Error; /* logged there, with the reason */
    memcpy(next->xPred, x, sizeof x);
    memcpy(next->tauPred, d->tauHeld, sizeof d->tauHeld);
    next->hPred = h;
    next->predValid = true;
    correctionFor(next, n, d->tauHeld);
    for (i = 0; i < 2 * n; i++) {
        if (!isfinite(next->xPred[i]) || !isfinite(next->correction[i])) {
            logError(comp, "doStep: the prediction of q, qdot from t = %.17g s over %g s is non-finite "
                     "(element %d of (q, qdot), held tau[1] = %g)", t, h, i + 1, d->tauHeld[0]);
            return Error;
        }
    }
    return OK;
}

/* z_k+1 = z_k - h k2 sign(s_k) for ST-NTSMC, with s_k from the measurement the law uses; the implicit
 * scheme's state (I5) for ST-NTSMC and NTSMC sign. */
static Status advanceIntegral(ModelInstance *comp, double h)
{
    double s[NTSMC_NMAX];
    const int n = M(n);
    int i;
    const int implicit = M(params).discretisation == NTSMC_DISC_IMPLICIT;
    if (M(params).law != NTSMC_LAW_ST_NTSMC && !implicit) return OK; /* no state to advance */
    if (implicit || ntsmc_act_limited(n, M(params).tau_max)) {
        /* the actuator's state update needs the whole law at t_k (ntsmc_control_step) */
        double qd[NTSMC_NMAX], vd[NTSMC_NMAX], ad[NTSMC_NMAX], M0[NTSMC_NMAX * NTSMC_NMAX], h0[NTSMC_NMAX];
        double u[NTSMC_NMAX], q[NTSMC_NMAX], qdot[NTSMC_NMAX];
        double next[NTSMC_ACT_STATE_LEN(NTSMC_NMAX)];
        double Ts = h;
        if (M(params).discretisation == NTSMC_DISC_IMPLICIT) {
            if (!(fabs(h - M(Ts)) <= 1e-9 * M(Ts))) {
                logError(comp, "doStep: communication step %.17g s differs from Ts = %.17g s, which the implicit "
                         "discretisation assumes: step with h = Ts or set Ts", h, M(Ts));
                return Error;
            }
            Ts = M(Ts);
        }
        measurement(comp, q, qdot);
        referenceAt(comp, qd, vd, ad);
        nominalAt(comp, q, qdot, M0, h0);
        if (ntsmc_control_step(&M(params), Ts, elapsedTime(comp), q, qdot, qd, vd, ad, M0, h0, M(state), u, s,
                               next) != 0) {
            char msg[320];
            ntsmc_nominal_check(n, M0, msg, sizeof msg);
            logError(comp, "at t = %.17g s %s: z cannot be advanced", comp->time, msg);
            return Error;
        }
        for (i = 0; i < NTSMC_ACT_STATE_LEN(n); i++) {
            if (!isfinite(next[i])) {
                logError(comp, "at t = %.17g s the controller state is non-finite (element %d = %g): z cannot be "
                         "advanced", comp->time, i + 1, next[i]);
                return Error;
            }
        }
        memcpy(M(state), next, (size_t)NTSMC_ACT_STATE_LEN(n) * sizeof next[0]);
        return OK;
    }
    if (comp->isDirtyValues) {
        /* s_k alone, the same surface (3) that calculateValues evaluates: the
         * torque is not needed to advance z */
        double qd[NTSMC_NMAX], vd[NTSMC_NMAX], ad[NTSMC_NMAX], e[NTSMC_NMAX], ed[NTSMC_NMAX], A[NTSMC_NMAX];
        double q[NTSMC_NMAX], qdot[NTSMC_NMAX];
        measurement(comp, q, qdot);
        referenceAt(comp, qd, vd, ad);
        for (i = 0; i < n; i++) {
            e[i] = q[i] - qd[i];
            ed[i] = qdot[i] - vd[i];
        }
        ntsmc_surface(&M(params), elapsedTime(comp), e, ed, s, A);
        for (i = 0; i < n; i++) {
            if (!isfinite(s[i])) {
                logError(comp, "at t = %.17g s the surface (3) is non-finite (s[%d] = %g) for q[%d] = %g, "
                         "qdot[%d] = %g: z cannot be advanced", comp->time, i + 1, s[i], i + 1, q[i], i + 1,
                         qdot[i]);
                return Error;
            }
        }
    } else {
        memcpy(s, M(s), (size_t)n * sizeof s[0]);
    }
    ntsmc_integral_update(&M(params), h, s, M(state)); /* state[0..n-1] is z */
    return OK;
}

Status doModelStep(ModelInstance *comp, double t, double h)
{
    DelayState next;
    /* comp->time == t; the prediction is computed first and committed only when the whole step succeeds */
    const bool pred = predicting(&comp->modelData);
    if (pred && predict(comp, t, h, &next) != OK) return Error;
    if (advanceIntegral(comp, h) != OK) return Error;
    if (pred) M(delay) = next;
    M(delay).measurementSet = false;
    M(delay).tauFromStale = false;
    return OK;
}

/* ---- the FMU state --------------------------------------------------------- */

#define F_(name, member, type, size, range, checked, per, lo, hi)                                             \
    {name, (uint32_t)offsetof(ModelData, member), (uint16_t)(size),                                            \
     (uint16_t)(sizeof(((ModelData *)0)->member) / (size)), type, range, checked, per, lo, hi},
#define F64(name, member, per) F_(name, member, FIELD_F64, sizeof(double), RANGE_FINITE, CHECKED_ALWAYS, per, 0, 0)
#define BOOL(name, member) F_(name, member, FIELD_BOOL, sizeof(bool), RANGE_BOOL, CHECKED_ALWAYS, PER_ALL, 0, 0)
#define I32(name, member, checked, lo, hi) F_(name, member, FIELD_I32, sizeof(int32_t), RANGE_INT, checked, PER_ALL, lo, hi)
/* the gains of ntsmc_law_params, in its order (ntsmc_core.h): finite (tau_max: or +INF), the choices in their
 * codes once initialization is over */
#define SF_GAIN_RANGE(inf) ((inf) ? RANGE_FINITE_OR_INF : RANGE_FINITE)
#define SF_GAIN_J(name, inf)                                                                                   \
    F_(#name, params.name, FIELD_F64, sizeof(double), SF_GAIN_RANGE(inf), CHECKED_ALWAYS, PER_JOINT, 0, 0)
#define SF_GAIN_D(name, inf)                                                                                   \
    F_(#name, params.name, FIELD_F64, sizeof(double), SF_GAIN_RANGE(inf), CHECKED_ALWAYS, PER_ALL, 0, 0)
#define SF_GAIN_I(name, lo, hi) I32(#name, params.name, CHECKED_AFTER_INIT, lo, hi)
typedef char bool_is_one_byte[sizeof(bool) == 1 ? 1 : -1];
typedef char enums_are_int32[sizeof(ntsmc_law) == sizeof(int32_t) && sizeof(int) == sizeof(int32_t) ? 1 : -1];

/* The joint counts n can take: the layout's, or 1..NTSMC_NMAX with the structural parameter. */
#define N_LO (ARRAY_LAYOUT ? 1 : LN)
#define N_HI (ARRAY_LAYOUT ? NTSMC_NMAX : LN)

/* Every field of ModelData in order; the names of the declared ones are those of modelDescription.xml.
 * Ranges: law, anti_windup and discretisation are fixed parameters the setters accept as any integer
 * until ExitInitializationMode checks them; n is checked by ExitConfigurationMode; the copies
 * params.law, params.n, ref.n always hold a law and a joint count (the start values or what
 * checkParameters copied). The doubles are finite (tau_max may be +inf): what they may hold beyond
 * that follows from the machine state, the parameters and the other fields (modelCanonicalState). */
static const StateField stateFields[] = {
    I32("n", n, ARRAY_LAYOUT ? CHECKED_OUTSIDE_CONFIGURATION : CHECKED_ALWAYS, N_LO, N_HI)
    I32("law", law, CHECKED_AFTER_INIT, NTSMC_LAW_ST_NTSMC, NTSMC_LAW_C_TSMC)
    BOOL("use_external_reference", use_external_reference)
    BOOL("use_external_model", use_external_model)
    I32("params.law", params.law, CHECKED_ALWAYS, NTSMC_LAW_ST_NTSMC, NTSMC_LAW_C_TSMC)
    I32("params.n", params.n, CHECKED_ALWAYS, N_LO, N_HI)
    NTSMC_LAW_GAINS(SF_GAIN_J, SF_GAIN_D, SF_GAIN_I)
    I32("ref.n", ref.n, CHECKED_ALWAYS, N_LO, N_HI)
    F64("offset", ref.offset, PER_JOINT)
    F64("amplitude", ref.amplitude, PER_JOINT)
    F64("omega", ref.omega, PER_ALL)
    F64("phase", ref.phase, PER_JOINT)
    F64("m1", nominal.m1, PER_ALL)
    F64("m2", nominal.m2, PER_ALL)
    F64("l1", nominal.l1, PER_ALL)
    F64("l2", nominal.l2, PER_ALL)
    F64("g", nominal.g, PER_ALL)
    F64("q", q, PER_JOINT)
    F64("qdot", qdot, PER_JOINT)
    F64("q_d", q_d, PER_JOINT)
    F64("qdot_d", qdot_d, PER_JOINT)
    F64("qddot_d", qddot_d, PER_JOINT)
    F64("M0", M0, PER_MATRIX)
    F64("h0", h0, PER_JOINT)
    F64("tau", tau, PER_JOINT)
    F64("s", s, PER_JOINT)
    F64("e", e, PER_JOINT)
    F64("edot", edot, PER_JOINT)
    F64("state", state, PER_STATE)
    F64("Ts", Ts, PER_ALL)
    BOOL("compensate_delay", compensate_delay)
    BOOL("delay.measurementSet", delay.measurementSet)
    BOOL("delay.tauFromStale", delay.tauFromStale)
    BOOL("delay.predValid", delay.predValid)
    I32("delay.nResiduals", delay.nResiduals, CHECKED_ALWAYS, 0, NTSMC_DELAY_HISTORY)
    F64("delay.tauHeld", delay.tauHeld, PER_JOINT)
    F64("delay.xPred", delay.xPred, PER_JOINT2)
    F64("delay.tauPred", delay.tauPred, PER_JOINT)
    F64("delay.hPred", delay.hPred, PER_ALL)
    F64("delay.correction", delay.correction, PER_JOINT2)
    F64("delay.residual", delay.residual, PER_JOINT2)
    F64("delay.tauRes", delay.tauRes, PER_JOINT)
};

const StateField *modelStateFields(size_t *count)
{
    *count = sizeof stateFields / sizeof stateFields[0];
    return stateFields;
}

/* Copies the elements [from, to) of the double array at `member` of `given` into m. */
#define KEEP(m, given, member, from, to)                                                                       \
    memcpy(&(m)->member[from], &(given)->member[from], (size_t)((to) - (from)) * sizeof(double))

/* What the API holds, given the probe's machine state, clock and parameters (the argument for each
 * line is what writes the field):
 * - Every byte of ModelData that is no declared variable holds its start value (setStartValues, Reset)
 *   until something below writes it: the elements beyond n of the scalar layouts, the derived copies,
 *   the outputs, the implicit scheme's state and the compensation's bookkeeping. A declared variable
 *   holds what its setter accepted (its range checked above and, once initialization is over, by
 *   checkParameters).
 * - Before initialization nothing else has run. In initialization mode a read of the outputs ran
 *   checkParameters (params.n = ref.n = n, params.law = law if law was valid) and calculateValues
 *   (the outputs and the held torque, n elements each).
 * - Once stepping, checkParameters has passed: params.law = law, params.n = ref.n = n. Each successful
 *   doStep (nSteps >= 1 from the first) advances the state for ST-NTSMC: z, and with the implicit
 *   discretisation (ST-NTSMC or NTSMC sign) dhat and spred, with primed = 1; with a torque limit act_next also sets primed = 1
 *   and carries dhat and spred, so with the explicit scheme they keep their start values and primed is
 *   0 or 1. With compensate_delay or the implicit scheme each step leaves a prediction (predValid, hPred = the step size,
 *   which doStep stores as stepSize) whose correction is correctionFor of the residuals and the
 *   predicted torque; otherwise the prediction fields keep their start values. measurementSet and
 *   tauFromStale change only after a step.
 * The doubles that come from the dynamics (z, dhat, spred, the prediction, residuals and outputs) have
 * no bound the API guarantees beyond finiteness: a plant can drive them anywhere. */
bool modelCanonicalState(ModelInstance *comp, const char *f, ModelInstance *probe)
{
    ModelInstance start;
    ModelData given;
    ModelData *m = &probe->modelData;
    unsigned char declared[sizeof(ModelData)];
    const int st = (int)probe->state;
    const bool stepping = st == StepMode || st == Terminated, stepped = stepping && probe->nSteps >= 1;
    unsigned int vr;
    size_t b;
    int n, i, j;

    memset(&start, 0, sizeof start);
    setStartValues(&start);
    memset(declared, 0, sizeof declared);
    for (vr = 0; vr < N_VARIABLES; vr++) {
        const ModelVariable *v = modelVariable(vr);
        const size_t size = storageSize(v->type);
        if (v->kind != Independent) memset(declared + v->offset, 1, size);
    }
    given = *m;
    for (b = 0; b < sizeof(ModelData); b++)
        if (!declared[b]) ((unsigned char *)m)[b] = ((const unsigned char *)&start.modelData)[b];
    if (st == Instantiated || st == ConfigurationMode) return true; /* n may be anything in configuration mode */

    n = m->n; /* 1..NTSMC_NMAX: checked outside configuration mode */
    if (stepping) {
        if (checkParameters(probe, f) != OK) return false; /* logged with the parameter and its range */
    } else {
        /* initialization mode: the copies are the start values or what a read of the outputs copied */
        m->params.law = given.params.law;
        m->params.n = m->ref.n = given.params.n == start.modelData.params.n ? given.params.n : n;
    }
    KEEP(m, &given, tau, 0, n);
    KEEP(m, &given, s, 0, n);
    KEEP(m, &given, e, 0, n);
    KEEP(m, &given, edot, 0, n);
    KEEP(m, &given, delay.tauHeld, 0, n);
    if (!stepped) return true;

    if (m->params.law == NTSMC_LAW_ST_NTSMC || m->params.discretisation == NTSMC_DISC_IMPLICIT) {
        const double primed = given.state[3 * n];
        if (m->params.discretisation == NTSMC_DISC_IMPLICIT) {
            KEEP(m, &given, state, n, 3 * n);
            m->state[3 * n] = 1.0;
        } else if (primed == 0.0 || primed == 1.0) {
            m->state[3 * n] = primed;
        }
    }
    m->delay.measurementSet = given.delay.measurementSet;
    m->delay.tauFromStale = given.delay.tauFromStale;
    if (predicting(m)) {
        DelayState *d = &m->delay;
        d->predValid = true;
        d->hPred = probe->stepSize;
        d->nResiduals = given.delay.nResiduals;
        KEEP(m, &given, delay.xPred, 0, 2 * n);
        KEEP(m, &given, delay.tauPred, 0, n);
        for (j = 0; j < NTSMC_DELAY_HISTORY; j++) {
            KEEP(m, &given, delay.residual[j], 0, 2 * n);
            KEEP(m, &given, delay.tauRes[j], 0, n);
        }
        correctionFor(d, n, d->tauPred);
        for (i = 2 * n; i < 2 * NTSMC_NMAX; i++) d->correction[i] = 0.0;
    }
    (void)comp;
    return true;
}
