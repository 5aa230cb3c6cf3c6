/* FMI 2.0 co-simulation API on top of cosimulation.c. Every function checks
 * the instance, the state machine and its pointer arguments, and logs why it
 * refuses. Model Exchange functions exist (importers may look them up) and
 * refuse: these FMUs are co-simulation only. */
#include <math.h>

#include "config.h"
#include "fmi2Functions.h"
#include "model.h"

/* Where each function may be called (FMI 2.0, section 4.2.4, co-simulation). */
#define MASK_Get (InitializationMode | StepMode | Terminated)
#define MASK_Set (Instantiated | InitializationMode | StepMode)

#define COMP ((ModelInstance *)c)

/* Every function names itself by __func__: its name is written once, in its definition. */
#define BEGIN(mask)                                                                                            \
    if (!c) return fmi2Error;                                                                           \
    if (invalidState(COMP, __func__, mask)) return fmi2Error

static fmi2Status notSupported(fmi2Component c, const char *f, const char *why)
{
    if (!c) return fmi2Error;
    logError(COMP, "%s: not supported: %s", f, why);
    return fmi2Error;
}

/* ---- common functions ----------------------------------------------------- */

const char *fmi2GetTypesPlatform(void)
{
    return fmi2TypesPlatform;
}

const char *fmi2GetVersion(void)
{
    return fmi2Version;
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    BEGIN(ANY_STATE);
    return (fmi2Status)setDebugLogging(COMP, loggingOn != fmi2False, nCategories, categories);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    (void)fmuResourceLocation; /* no resources */
    (void)visible;
    if (!functions) return NULL;
    if (fmuType != fmi2CoSimulation) {
        if (functions->logger)
            functions->logger(functions->componentEnvironment, instanceName ? instanceName : "?", fmi2Error,
                              "logStatusError",
                              "%s: " MODEL_NAME " is a co-simulation FMU; Model Exchange is not supported", __func__);
        return NULL;
    }
    return createModelInstance(functions->logger, functions->componentEnvironment, instanceName, fmuGUID,
                               loggingOn != fmi2False);
}

void fmi2FreeInstance(fmi2Component c)
{
    freeModelInstance(COMP);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    (void)toleranceDefined; /* fixed-step models: no tolerance; stopTime is not needed */
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    BEGIN(Instantiated);
    if (!isfinite(startTime)) {
        logError(COMP, "%s: startTime = %g must be finite", __func__, startTime);
        return fmi2Error;
    }
    COMP->time = COMP->stepBase = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    BEGIN(Instantiated);
    return (fmi2Status)enterInitializationMode(COMP, __func__, COMP->time);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    BEGIN(InitializationMode);
    return (fmi2Status)exitInitializationMode(COMP, __func__);
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    BEGIN(StepMode);
    return (fmi2Status)terminate(COMP);
}

fmi2Status fmi2Reset(fmi2Component c)
{
    BEGIN(ANY_STATE);
    return (fmi2Status)reset(COMP);
}

/* ---- getting and setting variables ---------------------------------------- */

#define CHECK_ARRAYS()                                                                                         \
    if (nvr > 0 && (nullPointer(COMP, __func__, "vr[]", vr) || nullPointer(COMP, __func__, "value[]", value))) \
    return fmi2Error

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    BEGIN(MASK_Get);
    CHECK_ARRAYS();
    return (fmi2Status)getValues(COMP, __func__, Float64Type, vr, nvr, value, NULL);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    BEGIN(MASK_Get);
    CHECK_ARRAYS();
    return (fmi2Status)getValues(COMP, __func__, Int32Type, vr, nvr, (void *)value, NULL);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    BEGIN(MASK_Get);
    CHECK_ARRAYS();
    return (fmi2Status)getValues(COMP, __func__, BooleanType, vr, nvr, value, NULL);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    BEGIN(MASK_Get);
    CHECK_ARRAYS();
    if (nvr == 0) return fmi2OK;
    logError(COMP, "%s: value reference %u (index 0 of the call): " MODEL_NAME " has no String variables", __func__,
             vr[0]);
    return fmi2Error;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    BEGIN(MASK_Set);
    CHECK_ARRAYS();
    return (fmi2Status)setValues(COMP, __func__, Float64Type, vr, nvr, value, NULL);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{
    BEGIN(MASK_Set);
    CHECK_ARRAYS();
    return (fmi2Status)setValues(COMP, __func__, Int32Type, vr, nvr, (const void *)value, NULL);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{
    BEGIN(MASK_Set);
    CHECK_ARRAYS();
    return (fmi2Status)setValues(COMP, __func__, BooleanType, vr, nvr, value, NULL);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    BEGIN(MASK_Set);
    CHECK_ARRAYS();
    if (nvr == 0) return fmi2OK;
    logError(COMP, "%s: value reference %u (index 0 of the call): " MODEL_NAME " has no String variables", __func__,
             vr[0]);
    return fmi2Error;
}

/* ---- FMU state ------------------------------------------------------------ */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    BEGIN(ANY_STATE);
    return (fmi2Status)getFMUState(COMP, __func__, FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    BEGIN(ANY_STATE);
    return (fmi2Status)setFMUState(COMP, __func__, FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    BEGIN(ANY_STATE);
    return (fmi2Status)freeFMUState(COMP, __func__, FMUstate);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    BEGIN(ANY_STATE);
    if (nullPointer(COMP, __func__, "FMUstate", FMUstate) ||
        nullPointer(COMP, __func__, "size", size))
        return fmi2Error;
    *size = serializedFMUStateSize();
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size)
{
    BEGIN(ANY_STATE);
    return (fmi2Status)serializeFMUState(COMP, __func__, FMUstate, (unsigned char *)serializedState,
                                         size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    BEGIN(ANY_STATE);
    return (fmi2Status)deserializeFMUState(COMP, __func__, (const unsigned char *)serializedState,
                                           size, FMUstate);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    return notSupported(c, __func__, "providesDirectionalDerivative=\"false\"");
}

/* ---- Model Exchange: refused ---------------------------------------------- */

#define ME_ONLY "Model Exchange function of a co-simulation FMU"

fmi2Status fmi2EnterEventMode(fmi2Component c)
{
    return notSupported(c, __func__, ME_ONLY);
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo)
{
    (void)eventInfo;
    return notSupported(c, __func__, ME_ONLY);
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c)
{
    return notSupported(c, __func__, ME_ONLY);
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation)
{
    (void)noSetFMUStatePriorToCurrentPoint, (void)enterEventMode, (void)terminateSimulation;
    return notSupported(c, __func__, ME_ONLY);
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time)
{
    (void)time;
    return notSupported(c, __func__, ME_ONLY);
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{
    (void)x, (void)nx;
    return notSupported(c, __func__, ME_ONLY);
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx)
{
    (void)derivatives, (void)nx;
    return notSupported(c, __func__, ME_ONLY);
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni)
{
    (void)eventIndicators, (void)ni;
    return notSupported(c, __func__, ME_ONLY);
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    (void)x, (void)nx;
    return notSupported(c, __func__, ME_ONLY);
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx)
{
    (void)x_nominal, (void)nx;
    return notSupported(c, __func__, ME_ONLY);
}

/* ---- co-simulation -------------------------------------------------------- */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr, (void)nvr, (void)order, (void)value;
    return notSupported(c, __func__, "canInterpolateInputs=\"false\"");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    (void)vr, (void)nvr, (void)order, (void)value;
    return notSupported(c, __func__, "maxOutputDerivativeOrder=\"0\"");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    (void)noSetFMUStatePriorToCurrentPoint; /* nothing is kept for a roll-back */
    BEGIN(StepMode);
    return (fmi2Status)doStep(COMP, __func__, currentCommunicationPoint, communicationStepSize);
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    /* doStep never returns fmi2Pending, so there is never a step to cancel */
    return notSupported(c, __func__, "doStep is synchronous (no step in progress)");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    BEGIN(StepMode | Terminated);
    if (nullPointer(COMP, __func__, "value", value)) return fmi2Error;
    if (s != fmi2DoStepStatus) {
        logError(COMP, "%s: status kind %d is not a fmi2Status", __func__, (int)s);
        return fmi2Error;
    }
    /* defined only after fmi2DoStep returned fmi2Pending, which never happens */
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    BEGIN(StepMode | Terminated);
    if (nullPointer(COMP, __func__, "value", value)) return fmi2Error;
    if (s != fmi2LastSuccessfulTime) {
        logError(COMP, "%s: status kind %d is not a Real status", __func__, (int)s);
        return fmi2Error;
    }
    *value = COMP->time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)s, (void)value;
    BEGIN(StepMode | Terminated);
    logWarning(COMP, "%s: FMI 2.0 defines no Integer status", __func__);
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    BEGIN(StepMode | Terminated);
    if (nullPointer(COMP, __func__, "value", value)) return fmi2Error;
    if (s != fmi2Terminated) {
        logError(COMP, "%s: status kind %d is not a Boolean status", __func__, (int)s);
        return fmi2Error;
    }
    *value = fmi2False; /* the models never ask to end the simulation */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    BEGIN(StepMode | Terminated);
    if (nullPointer(COMP, __func__, "value", value)) return fmi2Error;
    if (s != fmi2PendingStatus) {
        logError(COMP, "%s: status kind %d is not a String status", __func__, (int)s);
        return fmi2Error;
    }
    *value = "";
    return fmi2Discard;
}
