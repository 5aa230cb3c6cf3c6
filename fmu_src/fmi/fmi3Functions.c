/* FMI 3.0 co-simulation API on top of cosimulation.c. Every function checks
 * the instance, the state machine and its arguments, and logs why it refuses.
 * Functions for Model Exchange, Scheduled Execution, event mode, clocks and
 * variable types the models do not have exist (the standard requires them)
 * and refuse. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "config.h"
#include "fmi3Functions.h"
#include "model.h"

/* Where each function may be called (FMI 3.0, co-simulation state machine). */
#if defined(MODEL_HAS_ARRAYS)
#define MASK_Get0 (InitializationMode | StepMode | Terminated | ConfigurationMode) /* config: structural only */
#define MASK_Set0 (Instantiated | InitializationMode | StepMode | ConfigurationMode)
#else
#define MASK_Get0 (InitializationMode | StepMode | Terminated)
#define MASK_Set0 (Instantiated | InitializationMode | StepMode)
#endif
#if defined(MODEL_HAS_CLOCK) /* the clocked variables are checked one by one (cosimulation.c) */
#define MASK_Get (MASK_Get0 | EventMode | ClockActivationMode)
#define MASK_Set (MASK_Set0 | EventMode | ClockActivationMode)
#define MASK_Stepping (StepMode | EventMode | ClockActivationMode)
#else
#define MASK_Get MASK_Get0
#define MASK_Set MASK_Set0
#define MASK_Stepping StepMode
#endif

#define COMP ((ModelInstance *)instance)

/* Every function names itself by __func__: its name is written once, in its definition. */
#define BEGIN(mask)                                                                                            \
    if (!instance) return fmi3Error;                                                                           \
    if (invalidState(COMP, __func__, mask)) return fmi3Error

/* A refused instantiation, before there is an instance to log with: "<function>: <why>". */
static void refuseInstantiation(fmi3InstanceEnvironment env, fmi3LogMessageCallback logMessage, const char *f,
                                const char *why)
{
    char msg[512];
    if (!logMessage) return;
    snprintf(msg, sizeof msg, "%s: %s", f, why);
    logMessage(env, fmi3Error, "logStatusError", msg);
}

static fmi3Status notSupported(fmi3Instance instance, const char *f, const char *why)
{
    if (!instance) return fmi3Error;
    logError(COMP, "%s: not supported: %s", f, why);
    return fmi3Error;
}

/* The length of the name the master knows an element's variable by: the declared array's in the array layout
 * ("q" of "q[1]", "M0" of "M0[1,1]"), the whole name in the scalar layouts. */
static int declaredNameLength(const char *elementName)
{
#if defined(MODEL_HAS_ARRAYS)
    return (int)strcspn(elementName, "[");
#else
    return (int)strlen(elementName);
#endif
}

#if defined(MODEL_HAS_ARRAYS)

/* Array variables: each value reference stands for its elements (modelArrayElements),
 * nValues is the sum of their sizes. The elements are the model's scalar variables,
 * read and written one variable at a time by getValues / setValues. */
static bool elementsOf(ModelInstance *comp, const char *f, fmi3ValueReference vr, size_t index,
                       unsigned int elements[], size_t *count)
{
    if (modelArrayElements(comp, vr, elements, count)) return true;
    if (modelStructureValid(comp, f))
        logError(comp, "%s: unknown value reference %u (index %lu of the call)", f, (unsigned)vr,
                 (unsigned long)index);
    return false;
}

static fmi3Status accessArrays(ModelInstance *comp, const char *f, VariableType type, const fmi3ValueReference vr[],
                               size_t nvr, void *values, size_t nValues, bool set)
{
    const size_t width = type == Float64Type       ? sizeof(double)
                         : type == Int32Type       ? sizeof(int32_t)
                         : type == EnumerationType ? sizeof(int64_t)
                                                   : sizeof(BooleanValue);
    unsigned int elements[MODEL_MAX_ELEMENTS];
    size_t i, count, total = 0;
    ModelData backup;
    bool dirty = false;
    Status status = OK;
    if (nvr > 0 && (nullPointer(comp, f, "valueReferences", vr) || nullPointer(comp, f, "values", values)))
        return fmi3Error;
    /* the sizes first: a refused call changes nothing */
    for (i = 0; i < nvr; i++) {
        if (!elementsOf(comp, f, vr[i], i, elements, &count)) return fmi3Error;
        if (comp->state == ConfigurationMode && modelVariable(elements[0])->kind != StructuralParameter) {
            const char *name = modelVariable(elements[0])->name;
            logError(comp, "%s: %.*s (value reference %u, index %lu of the call): only the structural parameters can "
                     "be accessed in configuration mode", f, declaredNameLength(name), name, (unsigned)vr[i],
                     (unsigned long)i);
            return fmi3Error;
        }
        total += count;
    }
    if (nValues != total) {
        logError(comp, "%s: nValues = %lu, but the %lu value references have %lu values (the arrays have n = %d "
                 "elements, M0 n x n)", f, (unsigned long)nValues, (unsigned long)nvr, (unsigned long)total,
                 (int)comp->modelData.n);
        return fmi3Error;
    }
    if (set) { /* a set of several arrays is all or nothing */
        backup = comp->modelData;
        dirty = comp->isDirtyValues;
    }
    for (i = 0, total = 0; i < nvr; i++) {
        Status st;
        CallerRef ref;
        ref.vr = (unsigned int)vr[i];
        ref.index = i;
        elementsOf(comp, f, vr[i], i, elements, &count);
        st = set ? setValues(comp, f, type, elements, count, (const char *)values + total * width, &ref)
                 : getValues(comp, f, type, elements, count, (char *)values + total * width, &ref);
        total += count;
        if (st > status) status = st;
        if (set && st != OK) {
            comp->modelData = backup;
            comp->isDirtyValues = dirty;
            return (fmi3Status)st;
        }
        if (st >= Error) return (fmi3Status)st;
    }
    return (fmi3Status)status;
}

#define GET_VALUES(f, type, vr, nvr, values, nValues) accessArrays(COMP, f, type, vr, nvr, values, nValues, false)
#define SET_VALUES(f, type, vr, nvr, values, nValues)                                                          \
    accessArrays(COMP, f, type, vr, nvr, (void *)(values), nValues, true)
#else
static bool invalidArrays(ModelInstance *comp, const char *f, const fmi3ValueReference vr[], size_t nvr,
                          const void *values, size_t nValues);
#define GET_VALUES(f, type, vr, nvr, values, nValues)                                                          \
    (invalidArrays(COMP, f, vr, nvr, values, nValues) ? fmi3Error                                              \
                                                      : (fmi3Status)getValues(COMP, f, type, vr, nvr, values, NULL))
#define SET_VALUES(f, type, vr, nvr, values, nValues)                                                          \
    (invalidArrays(COMP, f, vr, nvr, values, nValues) ? fmi3Error                                              \
                                                      : (fmi3Status)setValues(COMP, f, type, vr, nvr, values, NULL))

/* Arrays of scalars: one value per value reference. */
static bool invalidArrays(ModelInstance *comp, const char *f, const fmi3ValueReference vr[], size_t nvr,
                          const void *values, size_t nValues)
{
    if (nvr > 0 && (nullPointer(comp, f, "valueReferences", vr) || nullPointer(comp, f, "values", values)))
        return true;
    if (nValues != nvr) {
        logError(comp, "%s: nValues = %lu, but %lu value references were given and every variable is a scalar",
                 f, (unsigned long)nValues, (unsigned long)nvr);
        return true;
    }
    return false;
}
#endif

/* For the types no model variable has: names what the reference really is. */
static fmi3Status wrongType(fmi3Instance instance, const char *f, const char *typeName, const fmi3ValueReference vr[],
                            size_t nvr)
{
    const ModelVariable *v;
    if (nvr == 0) return fmi3OK;
    if (nullPointer(COMP, f, "valueReferences", vr)) return fmi3Error;
#if defined(MODEL_HAS_ARRAYS)
    {
        unsigned int elements[MODEL_MAX_ELEMENTS] = {0}; /* every element defined, whatever the count */
        size_t count;
        v = modelArrayElements(COMP, vr[0], elements, &count) ? modelVariable(elements[0]) : NULL;
    }
#else
    v = modelVariable(vr[0]);
#endif
    if (v)
        logError(COMP, "%s: %.*s (value reference %u, index 0 of the call) is not of type %s: " MODEL_NAME
                 " has no %s variables", f, declaredNameLength(v->name), v->name, (unsigned)vr[0], typeName,
                 typeName);
    else
        logError(COMP, "%s: unknown value reference %u (index 0 of the call)", f, (unsigned)vr[0]);
    return fmi3Error;
}

/* ---- common functions ----------------------------------------------------- */

const char *fmi3GetVersion(void)
{
    return fmi3Version;
}

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    BEGIN(ANY_STATE);
    return (fmi3Status)setDebugLogging(COMP, loggingOn, nCategories, categories);
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    refuseInstantiation(instanceEnvironment, logMessage, __func__, MODEL_NAME " is a co-simulation FMU");
    return NULL;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate)
{
    /* no resources; steps never return early and there are no intermediate
     * updates, so earlyReturnAllowed and the required intermediate variables
     * change nothing */
    (void)resourcePath, (void)visible, (void)earlyReturnAllowed, (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables, (void)intermediateUpdate;
#if defined(MODEL_HAS_CLOCK)
    {
        ModelInstance *comp;
        if (!eventModeUsed) { /* FMI 3.0: for FMUs that have clocks, eventModeUsed = true is required */
            refuseInstantiation(instanceEnvironment, logMessage, __func__,
                                "eventModeUsed = false, but " MODEL_NAME " has a clock, which needs event mode: "
                                "instantiate with eventModeUsed = true, or use ntsmc_controller_fmi3.fmu (or "
                                "ntsmc_controller_n_fmi3.fmu), the same controller without a clock");
            return NULL;
        }
        comp = createModelInstance(logMessage, instanceEnvironment, instanceName, instantiationToken, loggingOn);
        if (comp) comp->interfaceType = EventModeCoSimulation;
        return comp;
    }
#else
    if (eventModeUsed) {
        refuseInstantiation(instanceEnvironment, logMessage, __func__,
                            "eventModeUsed = true, but " MODEL_NAME " has no event mode (hasEventMode=\"false\")");
        return NULL;
    }
    return createModelInstance(logMessage, instanceEnvironment, instanceName, instantiationToken, loggingOn);
#endif
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible,
                                               fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption)
{
#if defined(MODEL_HAS_CLOCK)
    ModelInstance *comp;
    /* one periodic clock whose ticks the master schedules: no countdown clock to announce, no preemption */
    (void)resourcePath, (void)visible, (void)clockUpdate, (void)lockPreemption, (void)unlockPreemption;
    comp = createModelInstance(logMessage, instanceEnvironment, instanceName, instantiationToken, loggingOn);
    if (comp) comp->interfaceType = ScheduledExecution;
    return comp;
#else
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    (void)clockUpdate, (void)lockPreemption, (void)unlockPreemption;
    refuseInstantiation(instanceEnvironment, logMessage, __func__, MODEL_NAME " is a co-simulation FMU");
    return NULL;
#endif
}

void fmi3FreeInstance(fmi3Instance instance)
{
    freeModelInstance(COMP);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    (void)toleranceDefined, (void)tolerance, (void)stopTimeDefined, (void)stopTime; /* fixed-step models */
    BEGIN(Instantiated);
    return (fmi3Status)enterInitializationMode(COMP, __func__, startTime);
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    Status status;
    BEGIN(InitializationMode);
    status = exitInitializationMode(COMP, __func__);
#if defined(MODEL_HAS_CLOCK)
    /* the first tick of the clock is at the start time: the master handles it next */
    if (status <= Warning) COMP->state = COMP->interfaceType == ScheduledExecution ? ClockActivationMode : EventMode;
#endif
    return (fmi3Status)status;
}

#if defined(MODEL_HAS_CLOCK)
fmi3Status fmi3EnterEventMode(fmi3Instance instance)
{
    BEGIN(StepMode);
    COMP->state = EventMode;
    return fmi3OK;
}
#else
fmi3Status fmi3EnterEventMode(fmi3Instance instance)
{
    return notSupported(instance, __func__, "hasEventMode=\"false\"");
}
#endif

fmi3Status fmi3Terminate(fmi3Instance instance)
{
    BEGIN(MASK_Stepping);
    return (fmi3Status)terminate(COMP);
}

fmi3Status fmi3Reset(fmi3Instance instance)
{
    BEGIN(ANY_STATE);
    return (fmi3Status)reset(COMP);
}

/* ---- getting and setting variables ---------------------------------------- */

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Float64 values[], size_t nValues)
{
    BEGIN(MASK_Get);
    return GET_VALUES(__func__, Float64Type, valueReferences, nValueReferences, values, nValues);
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Int32 values[], size_t nValues)
{
    BEGIN(MASK_Get);
    return GET_VALUES(__func__, Int32Type, valueReferences, nValueReferences, values, nValues);
}

/* The Enumeration variables, whose FMI 3.0 accessors are the Int64 ones. */
fmi3Status fmi3GetInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Int64 values[], size_t nValues)
{
    BEGIN(MASK_Get);
    return GET_VALUES(__func__, EnumerationType, valueReferences, nValueReferences, values, nValues);
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Boolean values[], size_t nValues)
{
    BEGIN(MASK_Get);
    return GET_VALUES(__func__, BooleanType, valueReferences, nValueReferences, values, nValues);
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Float64 values[], size_t nValues)
{
    BEGIN(MASK_Set);
    return SET_VALUES(__func__, Float64Type, valueReferences, nValueReferences, values, nValues);
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Int32 values[], size_t nValues)
{
    BEGIN(MASK_Set);
    return SET_VALUES(__func__, Int32Type, valueReferences, nValueReferences, values, nValues);
}

fmi3Status fmi3SetInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Int64 values[], size_t nValues)
{
    BEGIN(MASK_Set);
    return SET_VALUES(__func__, EnumerationType, valueReferences, nValueReferences, values, nValues);
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Boolean values[], size_t nValues)
{
    BEGIN(MASK_Set);
    return SET_VALUES(__func__, BooleanType, valueReferences, nValueReferences, values, nValues);
}

/* The variable types the models do not use. */
#define ABSENT_GETTER(fname, ctype, tname)                                                                      \
    fmi3Status fname(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
                     ctype values[], size_t nValues)                                                           \
    {                                                                                                          \
        (void)values, (void)nValues;                                                                           \
        BEGIN(MASK_Get);                                                                               \
        return wrongType(instance, __func__, tname, valueReferences, nValueReferences);                          \
    }
#define ABSENT_SETTER(fname, ctype, tname)                                                                      \
    fmi3Status fname(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
                     const ctype values[], size_t nValues)                                                     \
    {                                                                                                          \
        (void)values, (void)nValues;                                                                           \
        BEGIN(MASK_Set);                                                                               \
        return wrongType(instance, __func__, tname, valueReferences, nValueReferences);                          \
    }

ABSENT_GETTER(fmi3GetFloat32, fmi3Float32, "Float32")
ABSENT_GETTER(fmi3GetInt8, fmi3Int8, "Int8")
ABSENT_GETTER(fmi3GetUInt8, fmi3UInt8, "UInt8")
ABSENT_GETTER(fmi3GetInt16, fmi3Int16, "Int16")
ABSENT_GETTER(fmi3GetUInt16, fmi3UInt16, "UInt16")
ABSENT_GETTER(fmi3GetUInt32, fmi3UInt32, "UInt32")
ABSENT_GETTER(fmi3GetUInt64, fmi3UInt64, "UInt64")
ABSENT_GETTER(fmi3GetString, fmi3String, "String")
ABSENT_SETTER(fmi3SetFloat32, fmi3Float32, "Float32")
ABSENT_SETTER(fmi3SetInt8, fmi3Int8, "Int8")
ABSENT_SETTER(fmi3SetUInt8, fmi3UInt8, "UInt8")
ABSENT_SETTER(fmi3SetInt16, fmi3Int16, "Int16")
ABSENT_SETTER(fmi3SetUInt16, fmi3UInt16, "UInt16")
ABSENT_SETTER(fmi3SetUInt32, fmi3UInt32, "UInt32")
ABSENT_SETTER(fmi3SetUInt64, fmi3UInt64, "UInt64")
ABSENT_SETTER(fmi3SetString, fmi3String, "String")

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues)
{
    (void)valueSizes, (void)values, (void)nValues;
    BEGIN(MASK_Get);
    return wrongType(instance, __func__, "Binary", valueReferences, nValueReferences);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues)
{
    (void)valueSizes, (void)values, (void)nValues;
    BEGIN(MASK_Set);
    return wrongType(instance, __func__, "Binary", valueReferences, nValueReferences);
}

#if defined(MODEL_HAS_CLOCK)
/* True (and logged) unless every vr[] is the sample clock's. */
static bool notTheClock(ModelInstance *comp, const char *f, const fmi3ValueReference vr[], size_t nvr)
{
    size_t i;
    if (nvr > 0 && nullPointer(comp, f, "valueReferences", vr)) return true;
    for (i = 0; i < nvr; i++) {
        if (vr[i] != MODEL_CLOCK_VR) {
            logError(comp, "%s: value reference %u (index %lu of the call) is no clock: the sample clock is value "
                     "reference %u", f, (unsigned)vr[i], (unsigned long)i, MODEL_CLOCK_VR);
            return true;
        }
    }
    return false;
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Clock values[])
{
    size_t i;
    BEGIN(MASK_Get);
    if (notTheClock(COMP, __func__, valueReferences, nValueReferences)) return fmi3Error;
    if (nValueReferences > 0 && nullPointer(COMP, __func__, "values", values)) return fmi3Error;
    for (i = 0; i < nValueReferences; i++) values[i] = COMP->clockActive ? fmi3ClockActive : fmi3ClockInactive;
    return fmi3OK;
}

/* Event mode: activates the sample clock at a tick (the time must be the next tick), or deactivates it. */
fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Clock values[])
{
    size_t i;
    bool active;
    BEGIN(EventMode);
    if (notTheClock(COMP, __func__, valueReferences, nValueReferences)) return fmi3Error;
    if (nValueReferences == 0) return fmi3OK;
    if (nullPointer(COMP, __func__, "values", values)) return fmi3Error;
    for (i = 1; i < nValueReferences; i++) {
        if (values[i] != values[0]) {
            logError(COMP, "%s: the sample clock (value reference %u) is both activated and deactivated in one call",
                     __func__, MODEL_CLOCK_VR);
            return fmi3Error;
        }
    }
    active = values[0] == fmi3ClockActive;
    if (active && !COMP->clockActive) {
        if (!atNextTick(COMP, COMP->time)) {
            logError(COMP, "%s: t = %.17g s is no tick of the sample clock: its ticks are at the start time + k Ts, "
                     "Ts = %.17g s (the next at t = %.17g s)", __func__, COMP->time, modelClockInterval(COMP),
                     COMP->startTime + (double)COMP->ticks * modelClockInterval(COMP));
            return fmi3Error;
        }
        COMP->isDirtyValues = true; /* the outputs of this tick are computed from the inputs set for it */
    }
    COMP->clockActive = active;
    return fmi3OK;
}
#else
fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Clock values[])
{
    (void)values;
    BEGIN(MASK_Get);
    return wrongType(instance, __func__, "Clock", valueReferences, nValueReferences);
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Clock values[])
{
    (void)values;
    BEGIN(MASK_Set);
    return wrongType(instance, __func__, "Clock", valueReferences, nValueReferences);
}
#endif

/* ---- variable dependencies ------------------------------------------------ */

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t *nDependencies)
{
    (void)valueReference, (void)nDependencies;
    return notSupported(instance, __func__,
                        "the dependencies are declared in modelDescription.xml (ModelStructure)");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies)
{
    (void)dependent, (void)elementIndicesOfDependent, (void)independents, (void)elementIndicesOfIndependents;
    (void)dependencyKinds, (void)nDependencies;
    return notSupported(instance, __func__,
                        "the dependencies are declared in modelDescription.xml (ModelStructure)");
}

/* ---- FMU state ------------------------------------------------------------ */

#if defined(MODEL_HAS_CLOCK)
/* A clocked instance has no FMU state (canGetAndSetFMUState="false"): the state of its clock is not part of one. */
#define NO_STATE "canGetAndSetFMUState=\"false\": the clocked controller has no FMU state"

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    (void)FMUState;
    return notSupported(instance, __func__, NO_STATE);
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState)
{
    (void)FMUState;
    return notSupported(instance, __func__, NO_STATE);
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    (void)FMUState;
    return notSupported(instance, __func__, NO_STATE);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size)
{
    (void)FMUState, (void)size;
    return notSupported(instance, __func__, NO_STATE);
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size)
{
    (void)FMUState, (void)serializedState, (void)size;
    return notSupported(instance, __func__, NO_STATE);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState)
{
    (void)serializedState, (void)size, (void)FMUState;
    return notSupported(instance, __func__, NO_STATE);
}
#else
fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    BEGIN(ANY_STATE);
    return (fmi3Status)getFMUState(COMP, __func__, FMUState);
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState)
{
    BEGIN(ANY_STATE);
    return (fmi3Status)setFMUState(COMP, __func__, FMUState);
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    BEGIN(ANY_STATE);
    return (fmi3Status)freeFMUState(COMP, __func__, FMUState);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size)
{
    BEGIN(ANY_STATE);
    if (nullPointer(COMP, __func__, "FMUState", FMUState) ||
        nullPointer(COMP, __func__, "size", size))
        return fmi3Error;
    *size = serializedFMUStateSize();
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size)
{
    BEGIN(ANY_STATE);
    return (fmi3Status)serializeFMUState(COMP, __func__, FMUState, serializedState, size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState)
{
    BEGIN(ANY_STATE);
    return (fmi3Status)deserializeFMUState(COMP, __func__, serializedState, size, FMUState);
}
#endif

/* ---- derivatives, configuration, clocks, discrete states: not provided ---- */

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                        const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                        size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity)
{
    (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed, (void)sensitivity;
    (void)nSensitivity;
    return notSupported(instance, __func__, "providesDirectionalDerivatives=\"false\"");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                    size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity)
{
    (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed, (void)sensitivity;
    (void)nSensitivity;
    return notSupported(instance, __func__, "providesAdjointDerivatives=\"false\"");
}

#if defined(MODEL_HAS_ARRAYS)
/* Configuration mode: from Instantiated only (the structural parameters are fixed,
 * so there is no reconfiguration in step mode); the exit checks them and, if one is
 * refused, stays in configuration mode so that the master can correct it. */
fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance)
{
    BEGIN(Instantiated);
    COMP->state = ConfigurationMode;
    logEvent(COMP, "%s: the structural parameters may be set", __func__);
    return fmi3OK;
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance)
{
    BEGIN(ConfigurationMode);
    if (!modelStructureValid(COMP, __func__)) return fmi3Error;
    COMP->state = Instantiated;
    COMP->isDirtyValues = true;
    logEvent(COMP, "%s: structural parameters accepted", __func__);
    return fmi3OK;
}
#else
fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance)
{
    return notSupported(instance, __func__, "there are no structural parameters");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance)
{
    return notSupported(instance, __func__, "there are no structural parameters");
}
#endif

#define NO_CLOCKS "there are no clocks"

#if defined(MODEL_HAS_CLOCK)
#define MASK_Interval (InitializationMode | EventMode | ClockActivationMode)

/* The interval of the fixed periodic sample clock: Ts, a fixed parameter, so the master reads it in
 * initialization mode (changed there from the importer's point of view), unchanged afterwards. */
fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[])
{
    size_t i;
    double Ts;
    BEGIN(MASK_Interval);
    Ts = modelClockInterval(COMP);
    if (notTheClock(COMP, __func__, valueReferences, nValueReferences)) return fmi3Error;
    if (nValueReferences > 0 &&
        (nullPointer(COMP, __func__, "intervals", intervals) || nullPointer(COMP, __func__, "qualifiers", qualifiers)))
        return fmi3Error;
    if (!(Ts > 0.0) || !isfinite(Ts)) {
        logError(COMP, "%s: parameter Ts = %.17g is invalid: Ts, the interval of the sample clock, must be finite and "
                 "> 0 s", __func__, Ts);
        return fmi3Error;
    }
    for (i = 0; i < nValueReferences; i++) {
        intervals[i] = Ts;
        qualifiers[i] = COMP->state == InitializationMode ? fmi3IntervalChanged : fmi3IntervalUnchanged;
    }
    return fmi3OK;
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[])
{
    size_t i;
    BEGIN(MASK_Interval);
    if (notTheClock(COMP, __func__, valueReferences, nValueReferences)) return fmi3Error;
    if (nValueReferences > 0 && nullPointer(COMP, __func__, "shifts", shifts)) return fmi3Error;
    for (i = 0; i < nValueReferences; i++) shifts[i] = 0.0; /* the first tick is at the start time */
    return fmi3OK;
}

#undef NO_CLOCKS
#define NO_CLOCKS "the sample clock's interval is Ts (set the fixed parameter Ts), its shift 0: read them with " \
                  "fmi3GetIntervalDecimal and fmi3GetShiftDecimal"
#else
fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[])
{
    (void)valueReferences, (void)nValueReferences, (void)intervals, (void)qualifiers;
    return notSupported(instance, __func__, NO_CLOCKS);
}
#endif

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[])
{
    (void)valueReferences, (void)nValueReferences, (void)counters, (void)resolutions, (void)qualifiers;
    return notSupported(instance, __func__, NO_CLOCKS);
}

#if !defined(MODEL_HAS_CLOCK)
fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[])
{
    (void)valueReferences, (void)nValueReferences, (void)shifts;
    return notSupported(instance, __func__, NO_CLOCKS);
}
#endif

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[])
{
    (void)valueReferences, (void)nValueReferences, (void)counters, (void)resolutions;
    return notSupported(instance, __func__, NO_CLOCKS);
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[])
{
    (void)valueReferences, (void)nValueReferences, (void)intervals;
    return notSupported(instance, __func__, NO_CLOCKS);
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[])
{
    (void)valueReferences, (void)nValueReferences, (void)counters, (void)resolutions;
    return notSupported(instance, __func__, NO_CLOCKS);
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[])
{
    (void)valueReferences, (void)nValueReferences, (void)shifts;
    return notSupported(instance, __func__, NO_CLOCKS);
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[])
{
    (void)valueReferences, (void)nValueReferences, (void)counters, (void)resolutions;
    return notSupported(instance, __func__, NO_CLOCKS);
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance)
{
#if defined(MODEL_HAS_CLOCK)
    return notSupported(instance, __func__, "providesEvaluateDiscreteStates=\"false\"");
#else
    return notSupported(instance, __func__, "hasEventMode=\"false\"");
#endif
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime)
{
#if defined(MODEL_HAS_CLOCK)
    /* the tick: the outputs of the inputs set for it, then the controller's state over Ts */
    BEGIN(EventMode);
    if (COMP->clockActive) {
        Status status = clockTick(COMP, __func__);
        if (status > Warning) return (fmi3Status)status;
        COMP->clockActive = false;
    }
    if (discreteStatesNeedUpdate) *discreteStatesNeedUpdate = fmi3False;
    if (terminateSimulation) *terminateSimulation = fmi3False;
    if (nominalsOfContinuousStatesChanged) *nominalsOfContinuousStatesChanged = fmi3False;
    if (valuesOfContinuousStatesChanged) *valuesOfContinuousStatesChanged = fmi3False;
    /* the ticks are the clock's, which the master reads with fmi3GetIntervalDecimal: no time event */
    if (nextEventTimeDefined) *nextEventTimeDefined = fmi3False;
    if (nextEventTime) *nextEventTime = 0.0;
    return fmi3OK;
#else
    (void)discreteStatesNeedUpdate, (void)terminateSimulation, (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged, (void)nextEventTimeDefined, (void)nextEventTime;
    return notSupported(instance, __func__, "hasEventMode=\"false\"");
#endif
}

/* ---- Model Exchange: refused ---------------------------------------------- */

#define ME_ONLY "Model Exchange function of a co-simulation FMU"

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance)
{
    return notSupported(instance, __func__, ME_ONLY);
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation)
{
    (void)noSetFMUStatePriorToCurrentPoint, (void)enterEventMode, (void)terminateSimulation;
    return notSupported(instance, __func__, ME_ONLY);
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time)
{
    (void)time;
    return notSupported(instance, __func__, ME_ONLY);
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates)
{
    (void)continuousStates, (void)nContinuousStates;
    return notSupported(instance, __func__, ME_ONLY);
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates)
{
    (void)derivatives, (void)nContinuousStates;
    return notSupported(instance, __func__, ME_ONLY);
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators)
{
    (void)eventIndicators, (void)nEventIndicators;
    return notSupported(instance, __func__, ME_ONLY);
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[], size_t nContinuousStates)
{
    (void)continuousStates, (void)nContinuousStates;
    return notSupported(instance, __func__, ME_ONLY);
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[], size_t nContinuousStates)
{
    (void)nominals, (void)nContinuousStates;
    return notSupported(instance, __func__, ME_ONLY);
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators)
{
    (void)nEventIndicators;
    return notSupported(instance, __func__, ME_ONLY);
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates)
{
    (void)nContinuousStates;
    return notSupported(instance, __func__, ME_ONLY);
}

/* ---- co-simulation -------------------------------------------------------- */

#if defined(MODEL_HAS_CLOCK)
fmi3Status fmi3EnterStepMode(fmi3Instance instance)
{
    BEGIN(EventMode);
    if (COMP->clockActive) {
        logError(COMP, "%s: the sample clock is active at t = %.17g s: fmi3UpdateDiscreteStates handles its tick "
                 "before step mode", __func__, COMP->time);
        return fmi3Error;
    }
    COMP->state = StepMode;
    return fmi3OK;
}
#else
fmi3Status fmi3EnterStepMode(fmi3Instance instance)
{
    /* only defined as the way out of event mode, which these FMUs do not have */
    return notSupported(instance, __func__, "hasEventMode=\"false\" (step mode follows initialization)");
}
#endif

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues)
{
    (void)valueReferences, (void)nValueReferences, (void)orders, (void)values, (void)nValues;
    return notSupported(instance, __func__, "maxOutputDerivativeOrder=\"0\"");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
                      fmi3Float64 *lastSuccessfulTime)
{
    Status status;
    (void)noSetFMUStatePriorToCurrentPoint; /* nothing is kept for a roll-back */
    BEGIN(StepMode);
    if (nullPointer(COMP, __func__, "eventHandlingNeeded", eventHandlingNeeded) ||
        nullPointer(COMP, __func__, "terminateSimulation", terminateSimulation) ||
        nullPointer(COMP, __func__, "earlyReturn", earlyReturn) ||
        nullPointer(COMP, __func__, "lastSuccessfulTime", lastSuccessfulTime))
        return fmi3Error;
    status = doStep(COMP, __func__, currentCommunicationPoint, communicationStepSize);
#if defined(MODEL_HAS_CLOCK)
    /* a step that ends on the next tick: the master handles it in event mode */
    *eventHandlingNeeded = status <= Warning && atNextTick(COMP, COMP->time) ? fmi3True : fmi3False;
#else
    *eventHandlingNeeded = fmi3False;
#endif
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = COMP->time;
    return (fmi3Status)status;
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime)
{
#if defined(MODEL_HAS_CLOCK)
    BEGIN(ClockActivationMode);
    if (clockReference != MODEL_CLOCK_VR) {
        logError(COMP, "%s: clockReference = %u is no clock: the sample clock is value reference %u", __func__,
                 (unsigned)clockReference, MODEL_CLOCK_VR);
        return fmi3Error;
    }
    return (fmi3Status)activatePartition(COMP, __func__, activationTime);
#else
    (void)clockReference, (void)activationTime;
    return notSupported(instance, __func__, "Scheduled Execution is not supported");
#endif
}
