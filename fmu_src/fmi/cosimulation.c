/* The FMI-version independent part of the wrapper: instances, logging, the
 * state machine, variable access by value reference, doStep and the FMU state.
 * fmi2Functions.c and fmi3Functions.c translate the FMI API onto this. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model.h"

#define LOG_BUFFER_SIZE 1024 /* on the stack: logging never allocates */

/* Communication points closer than this (relative to max(1, |t|)) are the same
 * point: a master that computes t_k = k h instead of accumulating is off by a
 * few ulps, not by this much. */
#define TIME_TOLERANCE 1e-9

static const char *stateName(ModelState s)
{
    switch (s) {
    case Instantiated: return "Instantiated";
    case InitializationMode: return "InitializationMode";
    case StepMode: return "StepMode";
    case Terminated: return "Terminated";
    case ConfigurationMode: return "ConfigurationMode";
    case EventMode: return "EventMode";
    case ClockActivationMode: return "ClockActivationMode";
    }
    return "unknown";
}

static const char *typeName(VariableType t)
{
    switch (t) {
    case Float64Type: return FMI_VERSION == 2 ? "Real" : "Float64";
    case Int32Type: return FMI_VERSION == 2 ? "Integer" : "Int32";
    case BooleanType: return "Boolean";
    case EnumerationType: return FMI_VERSION == 2 ? "Enumeration" : "Enumeration (Int64)";
    }
    return "unknown";
}

static char *copyString(const char *s)
{
    const size_t n = strlen(s) + 1;
    char *c = (char *)malloc(n);
    if (c) memcpy(c, s, n);
    return c;
}

/* ---- logging -------------------------------------------------------------- */

static void logMessage(ModelInstance *comp, Status status, LogCategory category, const char *fmt, va_list args)
{
    static const char *const names[N_LOG_CATEGORIES] = LOG_CATEGORY_NAMES;
    char text[LOG_BUFFER_SIZE], escaped[2 * LOG_BUFFER_SIZE];
    size_t i, j = 0;

    if (!comp || !comp->logger || !comp->logCategories[category]) return;

    vsnprintf(text, sizeof text, fmt, args);
    /* FMI 2.0 loggers treat the message as a printf format: a literal % is %%. */
    for (i = 0; text[i] != '\0' && j + 2 < sizeof escaped; i++) {
        if (FMI_VERSION == 2 && text[i] == '%') escaped[j++] = '%';
        escaped[j++] = text[i];
    }
    escaped[j] = '\0';

#if FMI_VERSION == 2
    comp->logger(comp->componentEnvironment, comp->instanceName, (fmi2Status)status, names[category], escaped);
#else
    comp->logger(comp->componentEnvironment, (fmi3Status)status, names[category], escaped);
#endif
}

void logEvent(ModelInstance *comp, const char *fmt, ...)
{
    va_list args;
    va_start(args, fmt);
    logMessage(comp, OK, LOG_EVENTS, fmt, args);
    va_end(args);
}

void logWarning(ModelInstance *comp, const char *fmt, ...)
{
    va_list args;
    va_start(args, fmt);
    logMessage(comp, Warning, LOG_STATUS_WARNING, fmt, args);
    va_end(args);
}

void logError(ModelInstance *comp, const char *fmt, ...)
{
    va_list args;
    va_start(args, fmt);
    logMessage(comp, Error, LOG_STATUS_ERROR, fmt, args);
    va_end(args);
}

Status setDebugLogging(ModelInstance *comp, bool loggingOn, size_t nCategories, const char *const categories[])
{
    static const char *const names[N_LOG_CATEGORIES] = LOG_CATEGORY_NAMES;
    bool requested[N_LOG_CATEGORIES] = {false};
    size_t i;
    int c;

    if (nCategories == 0) { /* no list: all categories */
        for (c = 0; c < N_LOG_CATEGORIES; c++) comp->logCategories[c] = loggingOn;
        return OK;
    }
    if (nullPointer(comp, "setDebugLogging", "categories", categories)) return Error;
    /* validate the whole list first: a refused call changes nothing */
    for (i = 0; i < nCategories; i++) {
        bool known = false;
        if (nullPointer(comp, "setDebugLogging", "categories[i]", categories[i])) return Error;
        for (c = 0; c < N_LOG_CATEGORIES; c++) {
            if (strcmp(categories[i], names[c]) == 0) {
                requested[c] = true;
                known = true;
            }
        }
        if (!known) {
            logError(comp, "setDebugLogging: unknown log category \"%s\"; the categories are "
                     "logEvents, logStatusWarning, logStatusError", categories[i]);
            return Error;
        }
    }
    for (c = 0; c < N_LOG_CATEGORIES; c++)
        if (requested[c]) comp->logCategories[c] = loggingOn;
    return OK;
}

/* ---- instances ------------------------------------------------------------ */

/* The states in which a variable of kind k may be set (settable() says why not). */
static int setStatesOf(VariableKind k)
{
    const int early = Instantiated | InitializationMode;
    switch (k) {
    case FixedParameter:
    case ExactOutput: return early;
#if defined(MODEL_HAS_CLOCK)
    case TunableParameter: return early | StepMode | EventMode | ClockActivationMode;
    case Input: return early | EventMode | ClockActivationMode; /* clocked: while the clock ticks */
#else
    case TunableParameter:
    case Input: return early | StepMode;
#endif
    case StructuralParameter: return ConfigurationMode;
    case Independent:
    case CalculatedOutput: return 0;
    }
    return 0;
}

/* comp->access from modelVariable(): where each value lives and what may be done with it. */
static void buildAccess(ModelInstance *comp)
{
    unsigned int vr;
    for (vr = 0; vr < N_VARIABLES; vr++) {
        const ModelVariable *v = modelVariable(vr);
        VariableAccess *a = &comp->access[vr];
        memset(a, 0, sizeof *a);
        if (!v || !v->name) {
            a->type = ACCESS_UNKNOWN;
            continue;
        }
        a->offset = (uint32_t)(v->kind == Independent ? offsetof(ModelInstance, time)
                                                      : offsetof(ModelInstance, modelData) + v->offset);
        a->type = (uint8_t)accessType(v->type);
        a->calculated = v->kind == CalculatedOutput;
        a->setStates = (uint8_t)setStatesOf(v->kind);
        a->tunes = v->kind == TunableParameter;
        a->input = v->kind == Input;
#if defined(MODEL_HAS_CLOCK)
        a->clocked = v->kind == Input || v->kind == CalculatedOutput || v->kind == ExactOutput;
#endif
    }
}

static void crc32Table(uint32_t table[256]);

ModelInstance *createModelInstance(loggerType logger, void *componentEnvironment, const char *instanceName,
                                   const char *instantiationToken, bool loggingOn)
{
    ModelInstance tmp, *comp;
    int c;

    /* a stack instance so that refusals below are logged like any other */
    memset(&tmp, 0, sizeof tmp);
    tmp.logger = logger;
    tmp.componentEnvironment = componentEnvironment;
    tmp.instanceName = (char *)(instanceName ? instanceName : "?");
    tmp.logCategories[LOG_STATUS_ERROR] = true;

    if (!instanceName || instanceName[0] == '\0') {
        logError(&tmp, "Instantiate: the instance name must be a non-empty string");
        return NULL;
    }
    if (!instantiationToken || strcmp(instantiationToken, INSTANTIATION_TOKEN) != 0) {
        logError(&tmp, "Instantiate: wrong instantiation token / GUID \"%s\" for " MODEL_NAME
                 " (expected \"" INSTANTIATION_TOKEN "\")", instantiationToken ? instantiationToken : "(null)");
        return NULL;
    }
    comp = (ModelInstance *)calloc(1, sizeof(ModelInstance));
    if (!comp || !(comp->instanceName = copyString(instanceName))) {
        free(comp);
        logError(&tmp, "Instantiate: out of memory");
        return NULL;
    }
    comp->logger = logger;
    comp->componentEnvironment = componentEnvironment;
    /* errors are reported even without debug logging; the rest only when asked for */
    for (c = 0; c < N_LOG_CATEGORIES; c++) comp->logCategories[c] = loggingOn;
    comp->logCategories[LOG_STATUS_ERROR] = true;
    comp->state = Instantiated;
    crc32Table(comp->crc32);
    buildAccess(comp);
    setStartValues(comp);
    comp->isDirtyValues = true;
    logEvent(comp, "Instantiate: instance \"%s\" of " MODEL_NAME " created", comp->instanceName);
    return comp;
}

static void freeAllStates(ModelInstance *comp);

void freeModelInstance(ModelInstance *comp)
{
    if (!comp) return;
    freeAllStates(comp); /* FreeInstance frees all memory the FMU allocated, FMU states included */
    free(comp->instanceName);
    free(comp);
}

bool invalidState(ModelInstance *comp, const char *f, int mask)
{
    if (!comp) return true;
    if (!((int)comp->state & mask)) {
        logError(comp, "%s: illegal call sequence: not allowed in state %s", f, stateName(comp->state));
        return true;
    }
    return false;
}

bool nullPointer(ModelInstance *comp, const char *f, const char *arg, const void *p)
{
    if (p == NULL) {
        logError(comp, "%s: invalid argument %s = NULL", f, arg);
        return true;
    }
    return false;
}

/* ---- mode changes --------------------------------------------------------- */

Status enterInitializationMode(ModelInstance *comp, const char *f, double startTime)
{
    if (!isfinite(startTime)) {
        logError(comp, "%s: startTime = %g must be finite", f, startTime);
        return Error;
    }
    comp->time = startTime;
    comp->startTime = startTime;
    comp->stepBase = startTime;
    comp->stepSize = 0.0;
    comp->nSteps = 0;
    comp->isDirtyValues = true;
    comp->ticks = 0; /* the clock's first tick is at the start time */
    comp->clockActive = false;
    comp->state = InitializationMode;
    logEvent(comp, "%s: start time %.17g s", f, startTime);
    return OK;
}

Status exitInitializationMode(ModelInstance *comp, const char *f)
{
    /* refused with the instance left in initialization mode, so the master can
     * correct the parameter and call again */
    if (checkParameters(comp, f) != OK) return Error;
    comp->state = StepMode;
    logEvent(comp, "%s: parameters accepted, entering step mode", f);
    return OK;
}

Status terminate(ModelInstance *comp)
{
    comp->state = Terminated;
    logEvent(comp, "Terminate: at t = %.17g s", comp->time);
    return OK;
}

Status reset(ModelInstance *comp)
{
    memset(&comp->modelData, 0, sizeof comp->modelData);
    setStartValues(comp);
    comp->time = comp->startTime = comp->stepBase = comp->stepSize = 0.0;
    comp->nSteps = 0;
    comp->isDirtyValues = true;
    comp->ticks = 0;
    comp->clockActive = false;
    comp->state = Instantiated;
    logEvent(comp, "Reset: start values restored");
    return OK;
}

/* ---- variables ------------------------------------------------------------ */

/* The caller's value reference of element i of a get/set and its index in the call (CallerRef). */
static CallerRef callerOf(const unsigned int vr[], size_t i, const CallerRef *caller)
{
    CallerRef r;
    r.vr = caller ? caller->vr : vr[i];
    r.index = caller ? caller->index : i;
    return r;
}

static const ModelVariable *lookup(ModelInstance *comp, const char *f, VariableType type, unsigned int vr,
                                   CallerRef ref)
{
    const ModelVariable *v = modelVariable(vr);
    if (!v) {
        logError(comp, "%s: unknown value reference %u (index %lu of the call)", f, ref.vr, (unsigned long)ref.index);
        return NULL;
    }
    if (FMI_VERSION == 3 && v->type == EnumerationType && type != EnumerationType) {
        logError(comp, "%s: %s (value reference %u, index %lu of the call) is of type Enumeration: FMI 3.0 gets "
                 "and sets it through fmi3GetInt64 / fmi3SetInt64, not through the %s functions", f, v->name, ref.vr,
                 (unsigned long)ref.index, typeName(type));
        return NULL;
    }
    if (accessType(v->type) != type) {
        logError(comp, "%s: %s (value reference %u, index %lu of the call) is of type %s, not %s", f, v->name, ref.vr,
                 (unsigned long)ref.index, typeName(v->type), typeName(type));
        return NULL;
    }
    return v;
}

static bool settable(ModelInstance *comp, const char *f, const ModelVariable *v, CallerRef ref)
{
    const int early = Instantiated | InitializationMode, always = early | StepMode;
    char who[160];
    snprintf(who, sizeof who, "%s (value reference %u, index %lu of the call)", v->name, ref.vr,
             (unsigned long)ref.index);
    switch (v->kind) {
    case Independent:
        logError(comp, "%s: %s is the independent variable and cannot be set", f, who);
        return false;
    case CalculatedOutput:
        logError(comp, "%s: %s is a calculated output and cannot be set", f, who);
        return false;
    case FixedParameter:
    case ExactOutput:
        if ((int)comp->state & early) return true;
        logError(comp, "%s: %s is %s: it can only be set before ExitInitializationMode (the state is %s)", f,
                 who, v->kind == FixedParameter ? "a fixed parameter" : "an output with a start value",
                 stateName(comp->state));
        return false;
    case TunableParameter:
    case Input:
#if defined(MODEL_HAS_CLOCK)
        if (v->kind == Input) {
            logError(comp, "%s: %s is clocked by the sample clock: it can be set in initialization mode, in event "
                     "mode while the clock is active (fmi3SetClock) and in clock activation mode (the state is %s)",
                     f, who, stateName(comp->state));
            return false;
        }
        if ((int)comp->state & (always | EventMode | ClockActivationMode)) return true;
#else
        if ((int)comp->state & always) return true;
#endif
        logError(comp, "%s: %s cannot be set in state %s", f, who, stateName(comp->state));
        return false;
    case StructuralParameter:
        if (comp->state == ConfigurationMode) return true;
        logError(comp, "%s: %s is a structural parameter: it can only be set in configuration mode "
                 "(fmi3EnterConfigurationMode; the state is %s)", f, who, stateName(comp->state));
        return false;
    }
    return false;
}

#if defined(MODEL_HAS_CLOCK)
/* A clocked variable is accessed only while its clock ticks (FMI 3.0: in event mode while the clock is
 * active; in Scheduled Execution in clock activation mode) and in initialization mode (and, to set a
 * start value, before it): true, and logged, if vr is accessed at another time. */
static bool clockedRefused(ModelInstance *comp, const char *f, unsigned int vr, CallerRef ref, bool set)
{
    const int st = (int)comp->state;
    if (vr >= N_VARIABLES || !comp->access[vr].clocked) return false;
    if ((st & (Instantiated | InitializationMode | ClockActivationMode)) || (st == EventMode && comp->clockActive))
        return false;
    logError(comp, "%s: %s (value reference %u, index %lu of the call) is clocked by the sample clock: it can be %s "
             "only in event mode while the clock is active (fmi3SetClock), in clock activation mode and in "
             "initialization mode (the state is %s%s)", f, modelVariable(vr)->name, ref.vr, (unsigned long)ref.index,
             set ? "set" : "read", stateName(comp->state), st == EventMode ? ", the clock inactive" : "");
    return true;
}
#endif

/* The access entry of vr if it is a variable of `type`, else NULL (not logged: see lookup). */
static const VariableAccess *accessOf(const ModelInstance *comp, VariableType type, unsigned int vr)
{
    const VariableAccess *a = vr < N_VARIABLES ? &comp->access[vr] : NULL;
    return a && a->type == (uint8_t)type ? a : NULL;
}

Status getValues(ModelInstance *comp, const char *f, VariableType type, const unsigned int vr[], size_t nvr,
                 void *values, const CallerRef *caller)
{
    Status status = OK;
    size_t i;
    int needsOutputs = 0;
    const char *base = (const char *)comp;

#if defined(MODEL_HAS_CLOCK)
    for (i = 0; i < nvr; i++)
        if (accessOf(comp, type, vr[i]) && clockedRefused(comp, f, vr[i], callerOf(vr, i, caller), false))
            return Error;
#endif
    if (nvr > 0 && nvr == comp->nGetChecked && type == comp->getCheckedType &&
        memcmp(vr, comp->getChecked, nvr * sizeof vr[0]) == 0) {
        needsOutputs = comp->getCheckedCalculated;
    } else {
        for (i = 0; i < nvr; i++) {
            const VariableAccess *a = accessOf(comp, type, vr[i]);
            if (!a) {
                lookup(comp, f, type, vr[i], callerOf(vr, i, caller)); /* logs why */
                return Error;
            }
            needsOutputs |= a->calculated;
        }
        if (nvr > 0 && nvr <= GET_CHECKED_MAX) {
            memcpy(comp->getChecked, vr, nvr * sizeof vr[0]);
            comp->nGetChecked = nvr;
            comp->getCheckedType = type;
            comp->getCheckedCalculated = needsOutputs != 0;
        }
    }
    if (needsOutputs && comp->isDirtyValues) {
        /* in initialization mode the parameters have not been checked yet */
        if (comp->state == InitializationMode && checkParameters(comp, f) != OK) return Error;
        status = calculateValues(comp);
        if (status == OK) comp->isDirtyValues = false;
        if (status >= Error) return status; /* logged there: outputs it could not compute are not written */
    }
    switch (type) {
    case Float64Type:
        for (i = 0; i < nvr; i++) ((double *)values)[i] = *(const double *)(base + comp->access[vr[i]].offset);
        break;
    case Int32Type:
        for (i = 0; i < nvr; i++) ((int32_t *)values)[i] = *(const int32_t *)(base + comp->access[vr[i]].offset);
        break;
    case BooleanType:
        for (i = 0; i < nvr; i++) ((BooleanValue *)values)[i] = *(const bool *)(base + comp->access[vr[i]].offset);
        break;
    case EnumerationType: /* FMI 3.0: Int64 values of an int32_t */
        for (i = 0; i < nvr; i++) ((int64_t *)values)[i] = *(const int32_t *)(base + comp->access[vr[i]].offset);
        break;
    }
    return status;
}

Status setValues(ModelInstance *comp, const char *f, VariableType type, const unsigned int vr[], size_t nvr,
                 const void *values, const CallerRef *caller)
{
    ModelData backup;
    int tuning = 0;
    size_t i;
    char *base = (char *)comp;
    /* once initialized (step, event or clock activation mode) a tuned parameter is checked at once */
    const int stepMode = ((int)comp->state & (StepMode | EventMode | ClockActivationMode)) != 0;

    /* validate every value before writing any: a refused call changes nothing */
    for (i = 0; i < nvr; i++) {
        const VariableAccess *a = accessOf(comp, type, vr[i]);
        if (!a || !((int)comp->state & a->setStates)) {
            const ModelVariable *v = lookup(comp, f, type, vr[i], callerOf(vr, i, caller)); /* log why */
            if (v) settable(comp, f, v, callerOf(vr, i, caller));
            return Error;
        }
#if defined(MODEL_HAS_CLOCK)
        if (clockedRefused(comp, f, vr[i], callerOf(vr, i, caller), true)) return Error;
#endif
        if (type == Float64Type && !isfinite(((const double *)values)[i])
            && !(modelVariable(vr[i])->maybeInf && ((const double *)values)[i] == (double)INFINITY)) {
            const CallerRef ref = callerOf(vr, i, caller);
            logError(comp, "%s: %s (value reference %u, index %lu of the call) = %g refused: the value must be finite",
                     f, modelVariable(vr[i])->name, ref.vr, (unsigned long)ref.index, ((const double *)values)[i]);
            return Error;
        }
        if (type == EnumerationType
            && (((const int64_t *)values)[i] < INT32_MIN || ((const int64_t *)values)[i] > INT32_MAX)) {
            /* the items are checked where the Int32 parameters are (checkParameters); a value beyond Int32
             * cannot even be stored */
            const CallerRef ref = callerOf(vr, i, caller);
            logError(comp, "%s: %s (value reference %u, index %lu of the call) = %lld refused: it is no item of "
                     "the enumeration (the items are listed in modelDescription.xml)", f, modelVariable(vr[i])->name,
                     ref.vr, (unsigned long)ref.index, (long long)((const int64_t *)values)[i]);
            return Error;
        }
        tuning |= a->tunes & stepMode;
    }
    if (tuning) backup = comp->modelData;
    switch (type) {
    case Float64Type:
        for (i = 0; i < nvr; i++) *(double *)(base + comp->access[vr[i]].offset) = ((const double *)values)[i];
        break;
    case Int32Type:
        for (i = 0; i < nvr; i++) *(int32_t *)(base + comp->access[vr[i]].offset) = ((const int32_t *)values)[i];
        break;
    case BooleanType:
        for (i = 0; i < nvr; i++)
            *(bool *)(base + comp->access[vr[i]].offset) = ((const BooleanValue *)values)[i] != 0;
        break;
    case EnumerationType: /* in Int32 range: checked above */
        for (i = 0; i < nvr; i++)
            *(int32_t *)(base + comp->access[vr[i]].offset) = (int32_t)((const int64_t *)values)[i];
        break;
    }
#ifdef MODEL_HOOKS
    for (i = 0; i < nvr; i++)
        if (comp->access[vr[i]].input) inputSet(comp, modelVariable(vr[i]));
#endif
    if (tuning && checkParameters(comp, f) != OK) {
        comp->modelData = backup;
        return Error;
    }
    if (nvr > 0) comp->isDirtyValues = true;
    return OK;
}

/* ---- stepping ------------------------------------------------------------- */

/* time = stepBase + nSteps * stepSize after a step from t over h: no drift at a constant step. */
static void advanceTime(ModelInstance *comp, double t, double h)
{
    if (h != comp->stepSize || comp->nSteps == 0) {
        comp->stepBase = t;
        comp->stepSize = h;
        comp->nSteps = 0;
    }
    comp->nSteps++;
    comp->time = comp->stepBase + (double)comp->nSteps * comp->stepSize;
    comp->isDirtyValues = true;
}

#if defined(MODEL_HAS_CLOCK)
/* The time of tick k of the clock: startTime + k * interval. */
static double tickTime(const ModelInstance *comp, uint64_t k)
{
    return comp->startTime + (double)k * modelClockInterval(comp);
}

static bool sameTime(double a, double b)
{
    return fabs(a - b) <= TIME_TOLERANCE * (fabs(b) > 1.0 ? fabs(b) : 1.0);
}

bool atNextTick(const ModelInstance *comp, double t)
{
    return sameTime(t, tickTime(comp, comp->ticks));
}

/* A step from t over h of a clocked instance: it may neither leave a tick unhandled nor pass the next. */
static Status clockedStep(ModelInstance *comp, const char *f, double t, double h)
{
    const double next = tickTime(comp, comp->ticks);
    if (atNextTick(comp, t)) {
        logError(comp, "%s: the sample clock ticks at t = %.17g s and this tick was not handled: activate the clock "
                 "in event mode (fmi3SetClock, then fmi3UpdateDiscreteStates) before stepping", f, next);
        return Error;
    }
    if (t + h > next && !sameTime(t + h, next)) {
        logError(comp, "%s: a step from t = %.17g s over h = %.17g s passes the tick of the sample clock at t = %.17g s "
                 "(interval Ts = %.17g s): end the step on the tick and handle it in event mode", f, t, h, next,
                 modelClockInterval(comp));
        return Error;
    }
    return OK;
}

Status clockTick(ModelInstance *comp, const char *f)
{
    Status status;
    if (!atNextTick(comp, comp->time)) {
        logError(comp, "%s: t = %.17g s is no tick of the sample clock: the next tick is at t = %.17g s (interval Ts "
                 "= %.17g s from the start time)", f, comp->time, tickTime(comp, comp->ticks),
                 modelClockInterval(comp));
        return Error;
    }
    if (comp->isDirtyValues) { /* the outputs of the tick, from the inputs set for it */
        status = calculateValues(comp);
        if (status != OK) return status;
        comp->isDirtyValues = false;
    }
    status = doModelStep(comp, comp->time, modelClockInterval(comp));
    if (status != OK) return status;
    comp->ticks++;
    return OK;
}

Status activatePartition(ModelInstance *comp, const char *f, double activationTime)
{
    const double time0 = comp->time, stepBase0 = comp->stepBase, stepSize0 = comp->stepSize;
    const uint64_t nSteps0 = comp->nSteps;
    const bool dirty0 = comp->isDirtyValues;
    Status status;
    if (!isfinite(activationTime) || !atNextTick(comp, activationTime)) {
        logError(comp, "%s: activationTime = %.17g s is not the next tick of the sample clock, t = %.17g s (interval "
                 "Ts = %.17g s from the start time): activate every tick, in order", f, activationTime,
                 tickTime(comp, comp->ticks), modelClockInterval(comp));
        return Error;
    }
    if (comp->ticks > 0) advanceTime(comp, comp->time, modelClockInterval(comp)); /* as doStep over Ts */
    comp->isDirtyValues = true;
    status = clockTick(comp, f);
    if (status != OK) { /* a refused activation leaves the instance as it was */
        comp->time = time0;
        comp->stepBase = stepBase0;
        comp->stepSize = stepSize0;
        comp->nSteps = nSteps0;
        comp->isDirtyValues = dirty0;
    }
    return status;
}
#endif

Status doStep(ModelInstance *comp, const char *f, double currentCommunicationPoint, double communicationStepSize)
{
    const double t = currentCommunicationPoint, h = communicationStepSize;
    Status status;

    if (!isfinite(h) || !(h > 0.0)) {
        logError(comp, "%s: communicationStepSize = %g must be finite and > 0", f, h);
        return Error;
    }
    if (!isfinite(t) || fabs(t - comp->time) > TIME_TOLERANCE * (fabs(comp->time) > 1.0 ? fabs(comp->time) : 1.0)) {
        logError(comp, "%s: currentCommunicationPoint = %.17g s, but the FMU is at t = %.17g s", f, t, comp->time);
        return Error;
    }
    {
        /* a refused step must leave the instance as it was, clock included */
        const double time0 = comp->time, stepBase0 = comp->stepBase;
        const uint64_t nSteps0 = comp->nSteps;
        const bool dirty0 = comp->isDirtyValues;
        if (t != comp->time) { /* the master's clock, a few ulps off ours: adopt it */
            comp->time = t;
            comp->stepBase = t;
            comp->nSteps = 0;
            comp->isDirtyValues = true;
        }
#if defined(MODEL_HAS_CLOCK)
        /* the model changes at the ticks (clockTick): a step only moves the time, within one interval */
        status = clockedStep(comp, f, t, h);
#else
        status = doModelStep(comp, t, h);
#endif
        if (status != OK) {
            comp->time = time0;
            comp->stepBase = stepBase0;
            comp->nSteps = nSteps0;
            comp->isDirtyValues = dirty0;
            return status;
        }
    }
    advanceTime(comp, t, h);
    return OK;
}

double elapsedTime(const ModelInstance *comp)
{
    return (comp->stepBase - comp->startTime) + (double)comp->nSteps * comp->stepSize;
}

/* ---- FMU state ------------------------------------------------------------ */

/* The magic number tells this model's states (of this FMI version) from
 * anything else handed to fmi*SetFMUState or fmi*DeserializeFMUState. */
#define STATE_MAGIC ((uint32_t)MODEL_STATE_MAGIC + (uint32_t)FMI_VERSION)

/* The layout version of FMUStateData: bumped whenever its meaning changes, so a
 * state serialized by another build of this FMU is refused, not misread. */
#define STATE_FORMAT 7u /* 7: the residual history; 6: padding zero, derived fields as the API leaves them */

/* What a serialized FMU state holds, byte for byte. `checksum` is the CRC-32 of
 * the whole struct with the checksum field zero (padding is zeroed when stored),
 * so a flipped bit or a patched value is detected before anything is restored. */
typedef struct {
    uint32_t magic;
    uint32_t size;
    uint32_t format;
    uint32_t checksum;
    double time, startTime, stepBase, stepSize;
    uint64_t nSteps;
    int32_t state;
    int32_t isDirtyValues;
    ModelData modelData;
} FMUStateData;

#define HEADER_AS(label, name, type, range, lo, hi)                                                           \
    {label, (uint32_t)offsetof(FMUStateData, name), (uint16_t)sizeof(((FMUStateData *)0)->name), 1, type, range, \
     CHECKED_ALWAYS, PER_ALL, lo, hi}
#define HEADER(name, type, range, lo, hi) HEADER_AS(#name, name, type, range, lo, hi)
static const StateField headerFields[] = {
    HEADER(magic, FIELD_U32, RANGE_NONE, 0, 0),
    HEADER(size, FIELD_U32, RANGE_NONE, 0, 0),
    HEADER(format, FIELD_U32, RANGE_NONE, 0, 0),
    HEADER(checksum, FIELD_U32, RANGE_NONE, 0, 0),
    HEADER(time, FIELD_F64, RANGE_FINITE, 0, 0),
    HEADER(startTime, FIELD_F64, RANGE_FINITE, 0, 0),
    HEADER(stepBase, FIELD_F64, RANGE_FINITE, 0, 0),
    HEADER(stepSize, FIELD_F64, RANGE_FINITE, 0, 0),
    HEADER(nSteps, FIELD_U64, RANGE_NONE, 0, 0),  /* against the clock: validClock */
    HEADER_AS("machineState", state, FIELD_I32, RANGE_NONE, 0, 0), /* a ModelState: validClock */
    HEADER(isDirtyValues, FIELD_I32, RANGE_INT, 0, 1),
};
#define N_HEADER_FIELDS (sizeof headerFields / sizeof headerFields[0])

const StateField *stateHeaderFields(size_t *count)
{
    *count = N_HEADER_FIELDS;
    return headerFields;
}

size_t stateModelDataOffset(void)
{
    return offsetof(FMUStateData, modelData);
}

/* The model's fields of ModelData: its table, or (a model without one) its declared variables. */
static const StateField *modelFields(size_t *count)
{
#ifdef MODEL_STATE_FIELDS
    return modelStateFields(count);
#else
    *count = 0;
    return NULL;
#endif
}

/* The declared variable whose value starts at byte `offset` of ModelData, or NULL. */
static const ModelVariable *declaredAt(size_t offset)
{
    unsigned int vr;
    for (vr = 0; vr < N_VARIABLES; vr++) {
        const ModelVariable *v = modelVariable(vr);
        if (v && v->name && v->kind != Independent && v->offset == offset) return v;
    }
    return NULL;
}

void stateFieldName(size_t offset, char *name, size_t len)
{
    const size_t base = offsetof(FMUStateData, modelData);
    size_t i, n;
    const StateField *fields;
    for (i = 0; i < N_HEADER_FIELDS; i++)
        if (offset >= headerFields[i].offset && offset < headerFields[i].offset + headerFields[i].size) {
            snprintf(name, len, "%s", headerFields[i].name);
            return;
        }
    fields = modelFields(&n);
    if (offset >= base && offset < sizeof(FMUStateData)) {
        const size_t at = offset - base;
        for (i = 0; i < n; i++) {
            const StateField *fd = &fields[i];
            if (at >= fd->offset && at < fd->offset + (size_t)fd->size * fd->count) {
                const size_t k = (at - fd->offset) / fd->size;
                const ModelVariable *v = declaredAt(fd->offset + k * fd->size);
                char own[96];
                if (fd->count > 1) snprintf(own, sizeof own, "%s[%lu]", fd->name, (unsigned long)(k + 1));
                else snprintf(own, sizeof own, "%s", fd->name);
                if (v && strcmp(v->name, own) != 0) snprintf(name, len, "%s (%s)", own, v->name);
                else snprintf(name, len, "%s", own);
                return;
            }
        }
        if (n == 0) { /* no table: the declared variable whose value holds the byte, else the model's own */
            unsigned int vr;
            for (vr = 0; vr < N_VARIABLES; vr++) {
                const ModelVariable *v = modelVariable(vr);
                const size_t size = storageSize(v->type);
                if (v->kind != Independent && at >= v->offset && at < v->offset + size) {
                    snprintf(name, len, "%s", v->name);
                    return;
                }
            }
            snprintf(name, len, "byte %lu of the model's data", (unsigned long)at);
            return;
        }
    }
    snprintf(name, len, "padding byte %lu", (unsigned long)offset);
}

/* The element at p of field fd as text, for the refusals. */
static void formatElement(const StateField *fd, const unsigned char *p, char *text, size_t len)
{
    double x;
    int32_t i;
    uint32_t u;
    uint64_t w;
    switch (fd->type) {
    case FIELD_F64: memcpy(&x, p, sizeof x); snprintf(text, len, "%.17g", x); break;
    case FIELD_I32: memcpy(&i, p, sizeof i); snprintf(text, len, "%ld", (long)i); break;
    case FIELD_U32: memcpy(&u, p, sizeof u); snprintf(text, len, "%lu", (unsigned long)u); break;
    case FIELD_U64: memcpy(&w, p, sizeof w); snprintf(text, len, "%llu", (unsigned long long)w); break;
    default: snprintf(text, len, "%u", (unsigned)*p); break;
    }
}

/* Whether the range of fd applies in machine state st. */
static bool rangeApplies(const StateField *fd, int st)
{
    switch (fd->checked) {
    case CHECKED_AFTER_INIT: return st == StepMode || st == Terminated;
    case CHECKED_OUTSIDE_CONFIGURATION: return st != ConfigurationMode;
    default: return true;
    }
}

/* Every element of the fields against their range; `base` is where their offsets count from. */
static bool validFields(ModelInstance *comp, const char *f, const unsigned char *state, size_t base,
                        const StateField *fields, size_t n, int st)
{
    size_t i, k;
    for (i = 0; i < n; i++) {
        const StateField *fd = &fields[i];
        if (!rangeApplies(fd, st)) continue;
        for (k = 0; k < fd->count; k++) {
            const unsigned char *p = state + base + fd->offset + k * fd->size;
            const char *why = NULL;
            char name[128], text[40];
            double x;
            int32_t v;
            switch (fd->range) {
            case RANGE_FINITE:
            case RANGE_FINITE_OR_INF:
                memcpy(&x, p, sizeof x);
                if (!isfinite(x) && !(fd->range == RANGE_FINITE_OR_INF && x == (double)INFINITY))
                    why = fd->range == RANGE_FINITE ? "it must be finite" : "it must be finite or +inf";
                break;
            case RANGE_BOOL:
                if (*p > 1u) why = "it is not a boolean (0 or 1)";
                break;
            case RANGE_INT:
                memcpy(&v, p, sizeof v);
                if (v < fd->lo || v > fd->hi) why = "it is out of its range";
                break;
            default: break;
            }
            if (why) {
                stateFieldName(base + fd->offset + k * fd->size, name, sizeof name);
                formatElement(fd, p, text, sizeof text);
                if (fd->range == RANGE_INT)
                    logError(comp, "%s: the FMU state holds %s = %s: %s %ld..%ld", f, name, text, why,
                             (long)fd->lo, (long)fd->hi);
                else
                    logError(comp, "%s: the FMU state holds %s = %s: %s", f, name, text, why);
                return false;
            }
        }
    }
    return true;
}

/* The declared variables of a model without a field table: finite values, booleans that are booleans. */
static bool validDeclared(ModelInstance *comp, const char *f, const FMUStateData *s)
{
    unsigned int vr;
    for (vr = 0; vr < N_VARIABLES; vr++) {
        const ModelVariable *v = modelVariable(vr);
        const unsigned char *at = (const unsigned char *)&s->modelData + v->offset;
        if (v->kind == Independent) continue;
        if (v->type == Float64Type) {
            double x;
            memcpy(&x, at, sizeof x);
            if (!isfinite(x) && !(v->maybeInf && x == (double)INFINITY)) {
                logError(comp, "%s: the FMU state holds %s = %g; every value must be finite", f, v->name, x);
                return false;
            }
        } else if (v->type == BooleanType && *at > 1u) {
            logError(comp, "%s: the FMU state holds %s = %u, which is not a boolean", f, v->name, (unsigned)*at);
            return false;
        }
    }
    return true;
}

/* The machine state and the clock as the API leaves them (doStep, enterInitializationMode, reset):
 * before initialization nothing has run (FMI 2.0's SetupExperiment sets time = stepBase); in
 * initialization mode time = startTime = stepBase; once stepping, either no step has succeeded yet, or
 * nSteps >= 1 steps of stepSize > 0 from stepBase, time = stepBase + nSteps * stepSize exactly as doStep
 * computes it, and stepBase between the start time and the time. stepBase is a communication point
 * the master passed, which doStep accepts within TIME_TOLERANCE of its clock, hence the tolerance below
 * the start time. nSteps <= 2^53: (double)nSteps is then exact (no master runs 2^53 steps). */
static bool validClock(ModelInstance *comp, const char *f, const FMUStateData *s)
{
    const int st = s->state;
    const char *why = NULL;
    if (!(st == Instantiated || st == InitializationMode || st == StepMode || st == Terminated
#if defined(MODEL_HAS_ARRAYS)
          || st == ConfigurationMode
#endif
          )) {
        logError(comp, "%s: the FMU state holds machineState = %ld, which is not a machine state of " MODEL_NAME, f,
                 (long)st);
        return false;
    }
    if (st == Instantiated || st == ConfigurationMode) {
        if (s->isDirtyValues != 1) why = "isDirtyValues: outputs are never computed before initialization";
        else if (s->nSteps != 0 || s->stepSize != 0.0 || s->startTime != 0.0 || s->time != s->stepBase ||
                 (FMI_VERSION == 3 && s->time != 0.0))
            why = "time, startTime, stepBase, stepSize, nSteps: the clock has not started before initialization";
    } else if (st == InitializationMode) {
        if (s->nSteps != 0 || s->stepSize != 0.0 || s->time != s->startTime || s->stepBase != s->startTime)
            why = "time, startTime, stepBase, stepSize, nSteps: in initialization mode time = startTime = stepBase "
                  "and no step has been made";
    } else if (s->nSteps == 0) {
        if (s->stepSize != 0.0 || s->time != s->startTime || s->stepBase != s->startTime)
            why = "nSteps = 0, stepSize, time, stepBase: before the first step time = startTime = stepBase, "
                  "stepSize = 0";
    } else {
        const double tol = TIME_TOLERANCE * (fabs(s->startTime) > 1.0 ? fabs(s->startTime) : 1.0);
        if (s->nSteps > ((uint64_t)1 << 53)) why = "nSteps: more steps than (double)nSteps counts exactly (2^53)";
        else if (!(s->stepSize > 0.0)) why = "stepSize: after a step it is the step size, > 0";
        else if (s->time != s->stepBase + (double)s->nSteps * s->stepSize)
            why = "time, nSteps: time must be stepBase + nSteps * stepSize";
        else if (!(s->stepBase <= s->time) || !(s->stepBase >= s->startTime - tol))
            why = "stepBase: it must lie between startTime and time";
    }
    if (why) {
        logError(comp, "%s: the FMU state (machineState %s, time %.17g s, startTime %.17g s, stepBase %.17g s, stepSize "
                 "%.17g s, nSteps %llu) is not one the FMU can reach: %s", f, stateName((ModelState)st), s->time,
                 s->startTime, s->stepBase, s->stepSize, (unsigned long long)s->nSteps, why);
        return false;
    }
    return true;
}

/* An FMU state as handed to the master: the data first (so the pointer is
 * also a pointer to the data), then the links of its instance's list, so that
 * FreeInstance frees the states the master did not free. */
typedef struct StateBlock {
    FMUStateData data;
    struct StateBlock *prev, *next;
    ModelInstance *owner;
} StateBlock;

static StateBlock *newState(ModelInstance *comp, const char *f)
{
    StateBlock *b = (StateBlock *)calloc(1, sizeof(StateBlock));
    if (!b) {
        logError(comp, "%s: out of memory", f);
        return NULL;
    }
    b->owner = comp;
    b->next = (StateBlock *)comp->states;
    if (b->next) b->next->prev = b;
    comp->states = b;
    return b;
}

static void disposeState(StateBlock *b)
{
    if (b->prev) b->prev->next = b->next;
    else b->owner->states = b->next;
    if (b->next) b->next->prev = b->prev;
    memset(b, 0, sizeof *b); /* a stale pointer then fails the magic check */
    free(b);
}

static void freeAllStates(ModelInstance *comp)
{
    while (comp->states) disposeState((StateBlock *)comp->states);
}

/* CRC-32 (IEEE 802.3, reflected, polynomial 0xEDB88320; zlib's crc32), a byte per look-up in the instance's
 * table (made once, at instantiation, so nothing is global): a fifth of the work of the bitwise form, 8 shifts
 * per byte, on a state of several KiB. */
static void crc32Table(uint32_t table[256])
{
    uint32_t i, r;
    int k;
    for (i = 0; i < 256u; i++) {
        r = i;
        for (k = 0; k < 8; k++) r = (r >> 1) ^ (0xEDB88320u & (0u - (r & 1u)));
        table[i] = r;
    }
}

static uint32_t crc32Update(const uint32_t table[256], uint32_t c, const unsigned char *p, size_t n)
{
    size_t i;
    for (i = 0; i < n; i++) c = table[(c ^ p[i]) & 0xFFu] ^ (c >> 8);
    return c;
}

/* The CRC-32 of the state's bytes with its checksum field read as zero. */
static uint32_t stateChecksum(const ModelInstance *comp, const FMUStateData *s)
{
    const unsigned char zero[sizeof s->checksum] = {0};
    const unsigned char *bytes = (const unsigned char *)s;
    const size_t at = offsetof(FMUStateData, checksum), after = at + sizeof s->checksum;
    uint32_t c = 0xFFFFFFFFu;
    c = crc32Update(comp->crc32, c, bytes, at);
    c = crc32Update(comp->crc32, c, zero, sizeof zero);
    c = crc32Update(comp->crc32, c, bytes + after, sizeof *s - after);
    return c ^ 0xFFFFFFFFu;
}

/* The header and the bytes of a state: its magic, size, format and checksum. */
static bool validStateData(ModelInstance *comp, const char *f, const FMUStateData *s)
{
    if (s->magic != STATE_MAGIC || s->size != (uint32_t)sizeof(FMUStateData)) {
        logError(comp, "%s: the FMU state is not a state of this FMU (" MODEL_NAME ", FMI %d): magic = %lu, "
                 "size = %lu", f, FMI_VERSION, (unsigned long)s->magic, (unsigned long)s->size);
        return false;
    }
    if (s->format != STATE_FORMAT) {
        logError(comp, "%s: the FMU state has format %lu; this build of " MODEL_NAME " reads format %u", f,
                 (unsigned long)s->format, STATE_FORMAT);
        return false;
    }
    if (s->checksum != stateChecksum(comp, s)) {
        logError(comp, "%s: the FMU state is corrupt (its checksum does not match its bytes)", f);
        return false;
    }
    return true;
}

static void storeState(const ModelInstance *comp, FMUStateData *s);

/* The instance a state restores (setFMUState). */
static void restoreInto(ModelInstance *comp, const FMUStateData *s)
{
    comp->time = s->time;
    comp->startTime = s->startTime;
    comp->stepBase = s->stepBase;
    comp->stepSize = s->stepSize;
    comp->nSteps = s->nSteps;
    comp->state = (ModelState)s->state;
    comp->isDirtyValues = s->isDirtyValues != 0;
    comp->modelData = s->modelData;
}

/* What a restored state would put into the instance: every field in its range (the field table, the
 * machine state and clock), then the canonical round trip. A probe instance is built from the state;
 * the model puts into it what the API would hold (modelCanonicalState); with clean outputs
 * (!isDirtyValues) they are computed again from the probe's inputs, parameters and internal state, as
 * getValues would; the probe is stored again and must give the same bytes, or the first field that
 * differs is named. Without a model hook the parameters are checked as ExitInitializationMode checks
 * them, once initialization is over. */
static bool validStateContents(ModelInstance *comp, const char *f, const FMUStateData *s)
{
    const unsigned char *bytes = (const unsigned char *)s;
    const StateField *fields;
    size_t n, k;
    ModelInstance probe;
    FMUStateData canon;
    const unsigned char *cb = (const unsigned char *)&canon;
    loggerType logger;

    if (!validFields(comp, f, bytes, 0, headerFields, N_HEADER_FIELDS, s->state) || !validClock(comp, f, s))
        return false;
    fields = modelFields(&n);
    if (n > 0 ? !validFields(comp, f, bytes, offsetof(FMUStateData, modelData), fields, n, s->state)
              : !validDeclared(comp, f, s))
        return false;

    probe = *comp;
    probe.states = NULL;
    restoreInto(&probe, s);
#ifdef MODEL_HOOKS
    if (!modelCanonicalState(comp, f, &probe)) return false;
#else
    if ((s->state == StepMode || s->state == Terminated) && checkParameters(&probe, f) != OK) return false;
#endif
    if (!probe.isDirtyValues) {
        /* getValues computes them so: the parameters are checked first in initialization mode */
        if (probe.state == InitializationMode && checkParameters(&probe, f) != OK) return false;
        logger = probe.logger;
        probe.logger = NULL; /* its own refusal below says why */
        if (calculateValues(&probe) != OK) {
            logError(comp, "%s: the FMU state holds outputs marked as computed (isDirtyValues = 0) that its inputs, "
                     "parameters and internal state do not define", f);
            return false;
        }
        probe.logger = logger;
    }
    storeState(&probe, &canon);
    for (k = offsetof(FMUStateData, checksum) + sizeof canon.checksum; k < sizeof canon; k++) {
        if (bytes[k] != cb[k]) {
            char name[128];
            stateFieldName(k, name, sizeof name);
            logError(comp, "%s: the FMU state holds %s (byte %lu: 0x%02x) where the state's machine state, clock, "
                     "inputs, parameters and internal state give 0x%02x: it is not a state the FMU can produce", f,
                     name, (unsigned long)k, (unsigned)bytes[k], (unsigned)cb[k]);
            return false;
        }
    }
    return true;
}

static void storeState(const ModelInstance *comp, FMUStateData *s)
{
    const StateField *fields;
    size_t n, i;
    memset(s, 0, sizeof *s); /* padding too: the checksum covers every byte */
    s->magic = STATE_MAGIC;
    s->size = (uint32_t)sizeof(FMUStateData);
    s->format = STATE_FORMAT;
    s->time = comp->time;
    s->startTime = comp->startTime;
    s->stepBase = comp->stepBase;
    s->stepSize = comp->stepSize;
    s->nSteps = comp->nSteps;
    s->state = (int32_t)comp->state;
    s->isDirtyValues = comp->isDirtyValues;
    fields = modelFields(&n);
    if (n == 0) {
        s->modelData = comp->modelData;
    } else { /* field by field, so that ModelData's padding is zero whatever the instance's holds */
        for (i = 0; i < n; i++)
            memcpy((unsigned char *)&s->modelData + fields[i].offset,
                   (const unsigned char *)&comp->modelData + fields[i].offset,
                   (size_t)fields[i].size * fields[i].count);
    }
    s->checksum = stateChecksum(comp, s);
}

Status getFMUState(ModelInstance *comp, const char *f, void **state)
{
    StateBlock *b;
    if (nullPointer(comp, f, "FMUState", state)) return Error;
    if (*state) { /* overwrite a state this FMU returned before */
        if (!validStateData(comp, f, (const FMUStateData *)*state)) return Error;
        b = (StateBlock *)*state;
    } else if (!(b = newState(comp, f))) {
        return Error;
    }
    storeState(comp, &b->data);
    *state = b;
    return OK;
}

Status setFMUState(ModelInstance *comp, const char *f, const void *state)
{
    const FMUStateData *s = (const FMUStateData *)state;
    if (nullPointer(comp, f, "FMUState", state) || !validStateData(comp, f, s) || !validStateContents(comp, f, s))
        return Error; /* the instance is unchanged */
    restoreInto(comp, s);
    return OK;
}

Status freeFMUState(ModelInstance *comp, const char *f, void **state)
{
    if (nullPointer(comp, f, "FMUState", state)) return Error;
    if (*state == NULL) return OK;
    if (!validStateData(comp, f, (const FMUStateData *)*state)) return Error;
    disposeState((StateBlock *)*state);
    *state = NULL;
    return OK;
}

size_t serializedFMUStateSize(void)
{
    return sizeof(FMUStateData);
}

Status serializeFMUState(ModelInstance *comp, const char *f, const void *state, unsigned char *buffer, size_t size)
{
    if (nullPointer(comp, f, "FMUState", state) || nullPointer(comp, f, "serializedState", buffer)) return Error;
    if (!validStateData(comp, f, (const FMUStateData *)state)) return Error;
    if (size != sizeof(FMUStateData)) {
        logError(comp, "%s: size = %lu, but a serialized FMU state has %lu bytes", f, (unsigned long)size,
                 (unsigned long)sizeof(FMUStateData));
        return Error;
    }
    memcpy(buffer, state, sizeof(FMUStateData));
    return OK;
}

Status deserializeFMUState(ModelInstance *comp, const char *f, const unsigned char *buffer, size_t size,
                           void **state)
{
    FMUStateData tmp;
    StateBlock *b;
    if (nullPointer(comp, f, "serializedState", buffer) || nullPointer(comp, f, "FMUState", state)) return Error;
    if (size != sizeof(FMUStateData)) {
        logError(comp, "%s: size = %lu, but a serialized FMU state of " MODEL_NAME " has %lu bytes", f,
                 (unsigned long)size, (unsigned long)sizeof(FMUStateData));
        return Error;
    }
    memcpy(&tmp, buffer, sizeof tmp);
    if (!validStateData(comp, f, &tmp) || !validStateContents(comp, f, &tmp)) return Error;
    if (*state) {
        if (!validStateData(comp, f, (const FMUStateData *)*state)) return Error;
        b = (StateBlock *)*state;
    } else if (!(b = newState(comp, f))) {
        return Error;
    }
    b->data = tmp;
    *state = b;
    return OK;
}
