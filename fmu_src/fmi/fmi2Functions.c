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

#define BEGIN(name, mask)                                                                                       \
    if (!c) return fmi2Error;                                                                                  \
    if (invalidState(COMP, name, mask)) return fmi2Error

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
    BEGIN("fmi2SetDebugLogging", ANY_STATE);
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
                              "fmi2Instantiate: " MODEL_NAME " is a co-simulation FMU; Model Exchange is not supported");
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
    BEGIN("fmi2SetupExperiment", Instantiated);
    if (!isfinite(startTime)) {
        logError(COMP, "fmi2SetupExperiment: startTime = %g must be finite", startTime);
        return fmi2Error;
    }
    COMP->time = COMP->stepBase = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    BEGIN("fmi2EnterInitializationMode", Instantiated);
    return (fmi2Status)enterInitializationMode(COMP, "fmi2EnterInitializationMode", COMP->time);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    BEGIN("fmi2ExitInitializationMode", InitializationMode);
    return (fmi2Status)exitInitializationMode(COMP, "fmi2ExitInitializationMode");
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    BEGIN("fmi2Terminate", StepMode);
    return (fmi2Status)terminate(COMP);
}

fmi2Status fmi2Reset(fmi2Component c)
{
    BEGIN("fmi2Reset", ANY_STATE);
    return (fmi2Status)reset(COMP);
}

/* ---- getting and setting variables ---------------------------------------- */

#define CHECK_ARRAYS(name)                                                                                      \
    if (nvr > 0 && (nullPointer(COMP, name, "vr[]", vr) || nullPointer(COMP, name, "value[]", value)))        \
    return fmi2Error

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    BEGIN("fmi2GetReal", MASK_Get);
    CHECK_ARRAYS("fmi2GetReal");
    return (fmi2Status)getValues(COMP, "fmi2GetReal", Float64Type, vr, nvr, value, NULL);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    BEGIN("fmi2GetInteger", MASK_Get);
    CHECK_ARRAYS("fmi2GetInteger");
    return (fmi2Status)getValues(COMP, "fmi2GetInteger", Int32Type, vr, nvr, (void *)value, NULL);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    BEGIN("fmi2GetBoolean", MASK_Get);
    CHECK_ARRAYS("fmi2GetBoolean");
    return (fmi2Status)getValues(COMP, "fmi2GetBoolean", BooleanType, vr, nvr, value, NULL);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    BEGIN("fmi2GetString", MASK_Get);
    CHECK_ARRAYS("fmi2GetString");
    if (nvr == 0) return fmi2OK;
    logError(COMP, "fmi2GetString: value reference %u (index 0 of the call): " MODEL_NAME " has no String variables",
             vr[0]);
    return fmi2Error;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    BEGIN("fmi2SetReal", MASK_Set);
    CHECK_ARRAYS("fmi2SetReal");
    return (fmi2Status)setValues(COMP, "fmi2SetReal", Float64Type, vr, nvr, value, NULL);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{
    BEGIN("fmi2SetInteger", MASK_Set);
    CHECK_ARRAYS("fmi2SetInteger");
    return (fmi2Status)setValues(COMP, "fmi2SetInteger", Int32Type, vr, nvr, (const void *)value, NULL);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{
    BEGIN("fmi2SetBoolean", MASK_Set);
    CHECK_ARRAYS("fmi2SetBoolean");
    return (fmi2Status)setValues(COMP, "fmi2SetBoolean", BooleanType, vr, nvr, value, NULL);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    BEGIN("fmi2SetString", MASK_Set);
    CHECK_ARRAYS("fmi2SetString");
    if (nvr == 0) return fmi2OK;
    logError(COMP, "fmi2SetString: value reference %u (index 0 of the call): " MODEL_NAME " has no String variables",
             vr[0]);
    return fmi2Error;
}

/* ---- FMU state ------------------------------------------------------------ */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    BEGIN("fmi2GetFMUstate", ANY_STATE);
    return (fmi2Status)getFMUState(COMP, "fmi2GetFMUstate", FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    BEGIN("fmi2SetFMUstate", ANY_STATE);
    return (fmi2Status)setFMUState(COMP, "fmi2SetFMUstate", FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    BEGIN("fmi2FreeFMUstate", ANY_STATE);
    return (fmi2Status)freeFMUState(COMP, "fmi2FreeFMUstate", FMUstate);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    BEGIN("fmi2SerializedFMUstateSize", ANY_STATE);
    if (nullPointer(COMP, "fmi2SerializedFMUstateSize", "FMUstate", FMUstate) ||
        nullPointer(COMP, "fmi2SerializedFMUstateSize", "size", size))
        return fmi2Error;
    *size = serializedFMUStateSize();
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size)
{
    BEGIN("fmi2SerializeFMUstate", ANY_STATE);
    return (fmi2Status)serializeFMUState(COMP, "fmi2SerializeFMUstate", FMUstate, (unsigned char *)serializedState,
                                         size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    BEGIN("fmi2DeSerializeFMUstate", ANY_STATE);
    return (fmi2Status)deserializeFMUState(COMP, "fmi2DeSerializeFMUstate", (const unsigned char *)serializedState,
                                           size, FMUstate);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    return notSupported(c, "fmi2GetDirectionalDerivative", "providesDirectionalDerivative=\"false\"");
}

/* ---- Model Exchange: refused ---------------------------------------------- */

#define ME_ONLY "Model Exchange function of a co-simulation FMU"

fmi2Status fmi2EnterEventMode(fmi2Component c)
{
    return notSupported(c, "fmi2EnterEventMode", ME_ONLY);
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo)
{
    (void)eventInfo;
    return notSupported(c, "fmi2NewDiscreteStates", ME_ONLY);
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c)
{
    return notSupported(c, "fmi2EnterContinuousTimeMode", ME_ONLY);
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation)
{
    (void)noSetFMUStatePriorToCurrentPoint, (void)enterEventMode, (void)terminateSimulation;
    return notSupported(c, "fmi2CompletedIntegratorStep", ME_ONLY);
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time)
{
    (void)time;
    return notSupported(c, "fmi2SetTime", ME_ONLY);
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{
    (void)x, (void)nx;
    return notSupported(c, "fmi2SetContinuousStates", ME_ONLY);
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx)
{
    (void)derivatives, (void)nx;
    return notSupported(c, "fmi2GetDerivatives", ME_ONLY);
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni)
{
    (void)eventIndicators, (void)ni;
    return notSupported(c, "fmi2GetEventIndicators", ME_ONLY);
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    (void)x, (void)nx;
    return notSupported(c, "fmi2GetContinuousStates", ME_ONLY);
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx)
{
    (void)x_nominal, (void)nx;
    return notSupported(c, "fmi2GetNominalsOfContinuousStates", ME_ONLY);
}

/* ---- co-simulation -------------------------------------------------------- */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr, (void)nvr, (void)order, (void)value;
    return notSupported(c, "fmi2SetRealInputDerivatives", "canInterpolateInputs=\"false\"");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    (void)vr, (void)nvr, (void)order, (void)value;
    return notSupported(c, "fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder=\"0\"");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    (void)noSetFMUStatePriorToCurrentPoint; /* nothing is kept for a roll-back */
    BEGIN("fmi2DoStep", StepMode);
    return (fmi2Status)doStep(COMP, "fmi2DoStep", currentCommunicationPoint, communicationStepSize);
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    /* doStep never returns fmi2Pending, so there is never a step to cancel */
    return notSupported(c, "fmi2CancelStep", "doStep is synchronous (no step in progress)");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    BEGIN("fmi2GetStatus", StepMode | Terminated);
    if (nullPointer(COMP, "fmi2GetStatus", "value", value)) return fmi2Error;
    if (s != fmi2DoStepStatus) {
        logError(COMP, "fmi2GetStatus: status kind %d is not a fmi2Status", (int)s);
        return fmi2Error;
    }
    /* defined only after fmi2DoStep returned fmi2Pending, which never happens */
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    BEGIN("fmi2GetRealStatus", StepMode | Terminated);
    if (nullPointer(COMP, "fmi2GetRealStatus", "value", value)) return fmi2Error;
    if (s != fmi2LastSuccessfulTime) {
        logError(COMP, "fmi2GetRealStatus: status kind %d is not a Real status", (int)s);
        return fmi2Error;
    }
    *value = COMP->time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)s, (void)value;
    BEGIN("fmi2GetIntegerStatus", StepMode | Terminated);
    logWarning(COMP, "fmi2GetIntegerStatus: FMI 2.0 defines no Integer status");
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    BEGIN("fmi2GetBooleanStatus", StepMode | Terminated);
    if (nullPointer(COMP, "fmi2GetBooleanStatus", "value", value)) return fmi2Error;
    if (s != fmi2Terminated) {
        logError(COMP, "fmi2GetBooleanStatus: status kind %d is not a Boolean status", (int)s);
        return fmi2Error;
    }
    *value = fmi2False; /* the models never ask to end the simulation */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    BEGIN("fmi2GetStringStatus", StepMode | Terminated);
    if (nullPointer(COMP, "fmi2GetStringStatus", "value", value)) return fmi2Error;
    if (s != fmi2PendingStatus) {
        logError(COMP, "fmi2GetStringStatus: status kind %d is not a String status", (int)s);
        return fmi2Error;
    }
    *value = "";
    return fmi2Discard;
}
