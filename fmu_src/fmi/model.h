/* Shared FMI 2.0 / 3.0 co-simulation wrapper of ntsmc: the model instance, its
 * state machine, logging, variable access and FMU state, and the interface
 * every model (Controller/, Plant/) implements in its config.h and model.c.
 *
 * Compiled once per FMI version (FMI_VERSION = 2 or 3) together with one model.
 * No globals: everything an instance needs lives in its ModelInstance. */
#ifndef NTSMC_MODEL_H
#define NTSMC_MODEL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#if FMI_VERSION == 2
#include "fmi2FunctionTypes.h"
#elif FMI_VERSION == 3
#include "fmi3FunctionTypes.h"
#else
#error "FMI_VERSION must be defined as 2 or 3"
#endif

#include "config.h"

#if defined(__GNUC__)
#define NTSMC_PRINTF(f, a) __attribute__((format(printf, f, a)))
#else
#define NTSMC_PRINTF(f, a)
#endif

/* Same numbering as fmi2Status and fmi3Status (OK .. Fatal). */
typedef enum { OK, Warning, Discard, Error, Fatal } Status;

/* The states of the FMI 2.0 / 3.0 co-simulation state machine an instance can
 * be in (StepMode is FMI 2.0's stepComplete). Bits, so that a function's set of
 * allowed states is a mask. StepFailed/StepCanceled/Error never occur: doStep
 * is synchronous, and a refused call leaves the instance as it was. */
typedef enum {
    Instantiated = 1 << 0,
    InitializationMode = 1 << 1,
    StepMode = 1 << 2,
    Terminated = 1 << 3,
    ConfigurationMode = 1 << 4, /* FMI 3.0, models with structural parameters */
    EventMode = 1 << 5,         /* FMI 3.0 Co-Simulation with eventModeUsed, models with a clock */
    ClockActivationMode = 1 << 6 /* FMI 3.0 Scheduled Execution, models with a clock */
} ModelState;

#define ANY_STATE                                                                                              \
    (Instantiated | InitializationMode | StepMode | Terminated | ConfigurationMode | EventMode | ClockActivationMode)

/* How an FMI 3.0 instance was instantiated: a model with a clock (MODEL_HAS_CLOCK) is stepped in
 * Co-Simulation with event mode or activated in Scheduled Execution; every other model in plain
 * Co-Simulation. */
typedef enum { PlainCoSimulation, EventModeCoSimulation, ScheduledExecution } InterfaceType;

typedef enum { LOG_EVENTS, LOG_STATUS_WARNING, LOG_STATUS_ERROR, N_LOG_CATEGORIES } LogCategory;

/* The category names declared in every modelDescription.xml (LogCategories). */
#define LOG_CATEGORY_NAMES { "logEvents", "logStatusWarning", "logStatusError" }

/* EnumerationType: an FMI enumeration stored as int32_t. FMI 2.0 accesses it through fmi2GetInteger /
 * fmi2SetInteger (accessType gives Int32Type), FMI 3.0 through fmi3GetInt64 / fmi3SetInt64 (values int64_t). */
typedef enum { Float64Type, Int32Type, BooleanType, EnumerationType } VariableType;

/* The type of the get/set calls that serve a variable of type t. */
static inline VariableType accessType(VariableType t)
{
    return FMI_VERSION == 2 && t == EnumerationType ? Int32Type : t;
}

/* The bytes a variable of type t takes in ModelData. */
static inline size_t storageSize(VariableType t)
{
    return t == Float64Type ? sizeof(double) : t == BooleanType ? sizeof(bool) : sizeof(int32_t);
}

/* What a master may do with a variable; decides where fmi*Set* is accepted:
 * parameters and exact outputs (start values) before the end of
 * initialization, tunable parameters and inputs also in step mode. */
typedef enum {
    Independent,      /* time: read only */
    FixedParameter,
    TunableParameter, /* set in step mode: checked at once, refused as a whole if invalid */
    Input,
    ExactOutput,      /* output with initial="exact": its start value may be set */
    CalculatedOutput,
    StructuralParameter /* FMI 3.0, variability fixed: set in configuration mode only */
} VariableKind;

typedef struct {
    const char *name; /* as in modelDescription.xml */
    VariableType type;
    VariableKind kind;
    size_t offset;    /* of the value in ModelData (double, int32_t or bool) */
    bool maybeInf;    /* a Float64 that may be set to +INF (a limit that is off); other values must be finite */
} ModelVariable;

#if FMI_VERSION == 2
typedef fmi2CallbackLogger loggerType;
typedef fmi2Boolean BooleanValue; /* an int */
#else
typedef fmi3LogMessageCallback loggerType;
typedef fmi3Boolean BooleanValue; /* a bool */
#endif

/* Where fmi*Get* / fmi*Set* find a variable, one entry per value reference,
 * built once per instance from modelVariable(): the offset of its value from
 * the start of the ModelInstance (time included), its type, whether reading it
 * needs the outputs computed, and the states in which it may be set. The
 * accepted calls need no more than this; every refusal goes through the checks
 * that log why (lookup, settable). */
typedef struct {
    uint32_t offset;
    uint8_t type;      /* VariableType, or ACCESS_UNKNOWN */
    uint8_t calculated; /* a CalculatedOutput */
    uint8_t setStates; /* the ModelState mask in which it may be set (0: never) */
    uint8_t tunes;     /* a TunableParameter: set in step mode, the parameters are checked again */
    uint8_t input;     /* an Input: a set is reported to the model (MODEL_HOOKS) */
    uint8_t clocked;   /* an input or output of the model's clock (MODEL_HAS_CLOCK): accessed while it ticks */
} VariableAccess;

#define ACCESS_UNKNOWN 0xFFu
#define GET_CHECKED_MAX 16

typedef struct {
    /* The FMU state (fmi*GetFMUState) is exactly these members. */
    double time;
    double startTime; /* of the experiment (EnterInitializationMode) */
    double stepBase;  /* time = stepBase + nSteps * stepSize: no drift at a constant step */
    double stepSize;
    uint64_t nSteps;
    ModelState state;
    bool isDirtyValues; /* inputs, parameters or time changed since the outputs were computed */
    ModelData modelData;

    /* Not part of the FMU state. */
    char *instanceName;
    loggerType logger;
    void *componentEnvironment;
    bool logCategories[N_LOG_CATEGORIES];
    void *states; /* the FMU states allocated for this instance and not yet freed: freed with it */
    VariableAccess access[N_VARIABLES]; /* by value reference */
    /* The value references of the last fmi*Get* call that passed the checks (a master asks for the same
     * outputs every step): the same list of the same type passes them again, compared value by value. */
    unsigned int getChecked[GET_CHECKED_MAX];
    size_t nGetChecked; /* 0: none */
    VariableType getCheckedType;
    bool getCheckedCalculated; /* the list holds a CalculatedOutput */
    /* The clock of a model that has one (MODEL_HAS_CLOCK); an instance with a clock has no FMU state. */
    InterfaceType interfaceType;
    bool clockActive; /* set in event mode (fmi3SetClock), until fmi3UpdateDiscreteStates */
    uint64_t ticks;   /* the clock ticks handled: the next one is at startTime + ticks * the interval */
    uint32_t crc32[256]; /* the CRC-32 table of the FMU states' checksums, made at instantiation */
} ModelInstance;

#define M(v) (comp->modelData.v)

/* ---- implemented by each model (model.c) ---------------------------------- */

/* The variable with value reference vr, or NULL. */
const ModelVariable *modelVariable(unsigned int vr);
/* Start values of every variable (modelDescription.xml's start attributes). */
void setStartValues(ModelInstance *comp);
/* Outputs from inputs and parameters at comp->time; never leaves a non-finite output. */
Status calculateValues(ModelInstance *comp);
/* Checks every parameter; logs the first invalid one with its allowed range. */
Status checkParameters(ModelInstance *comp, const char *caller);
/* Advances the model from t to t + h with the inputs set at t. */
Status doModelStep(ModelInstance *comp, double t, double h);
#if defined(MODEL_HAS_CLOCK)
/* The interval of the model's time-based periodic clock (value reference MODEL_CLOCK_VR), from its
 * parameters; the clock ticks at startTime + k * interval, k = 0, 1, ... */
double modelClockInterval(const ModelInstance *comp);
#endif
#if defined(MODEL_HAS_ARRAYS)
/* The element variables (value references of modelVariable) of the FMI 3.0 variable
 * vr, in row-major order, sized by the structural parameters: false if vr is unknown.
 * elements has room for MODEL_MAX_ELEMENTS. */
bool modelArrayElements(const ModelInstance *comp, unsigned int vr, unsigned int elements[], size_t *count);
/* Whether the structural parameters are valid (logged with the allowed range if not). */
bool modelStructureValid(ModelInstance *comp, const char *caller);
#endif

/* ---- the FMU state, field by field ----------------------------------------- */

/* One field of a serialized FMU state: `count` elements of one type at `offset` (from the start of the
 * state for the wrapper's header fields, from the start of ModelData for a model's fields), and what an
 * element can ever hold. SetFMUState and DeserializeFMUState check every element against it before
 * anything else reads the state; the bytes no field covers are padding and must be zero. */
typedef enum { FIELD_F64, FIELD_I32, FIELD_U32, FIELD_U64, FIELD_BOOL } FieldType;
typedef enum {
    RANGE_NONE,          /* any bit pattern of its type: checked by the wrapper's own code (magic, CRC, ...) */
    RANGE_FINITE,        /* a finite double */
    RANGE_FINITE_OR_INF, /* a finite double or +INF (a limit that is off) */
    RANGE_BOOL,          /* a bool, exactly 0 or 1 */
    RANGE_INT            /* an int32_t in lo..hi */
} FieldRange;
/* When lo..hi of a RANGE_INT field applies: in every machine state, only once initialization is over
 * (a fixed parameter the setters accept as any value, checked by ExitInitializationMode), or in every
 * machine state but configuration mode (a structural parameter, checked by ExitConfigurationMode). */
typedef enum { CHECKED_ALWAYS, CHECKED_AFTER_INIT, CHECKED_OUTSIDE_CONFIGURATION } FieldChecked;
/* How many elements a model's array field uses for n joints (the others hold their start values):
 * all of them, n, 2n (q and qdot), n x n of NTSMC_NMAX columns, 3n + 1 (the implicit scheme's state). */
typedef enum { PER_ALL, PER_JOINT, PER_JOINT2, PER_MATRIX, PER_STATE } FieldPer;

typedef struct {
    const char *name;
    uint32_t offset;
    uint16_t size;  /* of one element */
    uint16_t count; /* elements */
    uint8_t type;   /* FieldType */
    uint8_t range;  /* FieldRange */
    uint8_t checked; /* FieldChecked */
    uint8_t per;    /* FieldPer */
    int32_t lo, hi; /* RANGE_INT */
} StateField;

#ifdef MODEL_STATE_FIELDS
/* Every field of ModelData, in order (a model's config.h defines MODEL_STATE_FIELDS): with it a state's
 * padding is checked to be zero and every refusal names the field. Without it the declared variables
 * are checked and the rest of ModelData is the model's own. */
const StateField *modelStateFields(size_t *count);
#endif

#ifdef MODEL_HOOKS
/* Optional (a model's config.h defines MODEL_HOOKS): setValues reports each input it wrote, and
 * SetFMUState / DeserializeFMUState hand the model a probe instance holding the state to restore (its
 * fields already checked against the field table): the model puts into the probe what the API would
 * hold given the probe's machine state, clock, inputs and parameters (the copies it derives, the start
 * values of what the machine state has not written yet, ...), and the wrapper refuses the state if its
 * bytes differ from the probe's, naming the field. False: refused, logged by the model. */
void inputSet(ModelInstance *comp, const ModelVariable *v);
bool modelCanonicalState(ModelInstance *comp, const char *f, ModelInstance *probe);
#endif

/* ---- provided by cosimulation.c ------------------------------------------- */

ModelInstance *createModelInstance(loggerType logger, void *componentEnvironment, const char *instanceName,
                                   const char *instantiationToken, bool loggingOn);
void freeModelInstance(ModelInstance *comp);

void logEvent(ModelInstance *comp, const char *fmt, ...) NTSMC_PRINTF(2, 3);
void logWarning(ModelInstance *comp, const char *fmt, ...) NTSMC_PRINTF(2, 3);
void logError(ModelInstance *comp, const char *fmt, ...) NTSMC_PRINTF(2, 3);

/* True (and logged) if comp is NULL or not in one of the states of mask. */
bool invalidState(ModelInstance *comp, const char *f, int mask);
/* True (and logged) if p is NULL. */
bool nullPointer(ModelInstance *comp, const char *f, const char *arg, const void *p);

Status setDebugLogging(ModelInstance *comp, bool loggingOn, size_t nCategories, const char *const categories[]);

Status enterInitializationMode(ModelInstance *comp, const char *f, double startTime);
Status exitInitializationMode(ModelInstance *comp, const char *f);
Status terminate(ModelInstance *comp);
Status reset(ModelInstance *comp);

/* What a refusal of getValues / setValues names: the value reference the caller passed and its index in
 * the call, never an element's own (an FMI 3.0 array's elements are the model's scalar variables). */
typedef struct {
    unsigned int vr;
    size_t index;
} CallerRef;

/* values points to double, int32_t or BooleanValue according to type; one value per reference. caller:
 * NULL when vr[] is the caller's own list, else the one value reference whose elements vr[] are. */
Status getValues(ModelInstance *comp, const char *f, VariableType type, const unsigned int vr[], size_t nvr,
                 void *values, const CallerRef *caller);
Status setValues(ModelInstance *comp, const char *f, VariableType type, const unsigned int vr[], size_t nvr,
                 const void *values, const CallerRef *caller);

Status doStep(ModelInstance *comp, const char *f, double currentCommunicationPoint, double communicationStepSize);
#if defined(MODEL_HAS_CLOCK)
/* The clock (MODEL_HAS_CLOCK). doStep of a clocked instance advances only the time (the model changes at
 * the ticks) and refuses a step that starts on a tick not yet handled or ends past the next one.
 * atNextTick: t is the time of the next tick (startTime + ticks * interval, to TIME_TOLERANCE). clockTick
 * handles the tick at comp->time (which must be the next one): the outputs from the inputs set for it,
 * then the model's step over one interval (doModelStep). activatePartition (Scheduled Execution) moves the
 * time to the tick at activationTime, which must be the next one, as doStep over one interval would, and
 * handles it. */
bool atNextTick(const ModelInstance *comp, double t);
Status clockTick(ModelInstance *comp, const char *f);
Status activatePartition(ModelInstance *comp, const char *f, double activationTime);
#endif
/* comp->time - startTime, computed as (stepBase - startTime) + nSteps * stepSize
 * so that it is exactly k h after k steps of h from any start time. */
double elapsedTime(const ModelInstance *comp);

Status getFMUState(ModelInstance *comp, const char *f, void **state);
Status setFMUState(ModelInstance *comp, const char *f, const void *state);
Status freeFMUState(ModelInstance *comp, const char *f, void **state);
size_t serializedFMUStateSize(void);
Status serializeFMUState(ModelInstance *comp, const char *f, const void *state, unsigned char *buffer,
                         size_t size);
Status deserializeFMUState(ModelInstance *comp, const char *f, const unsigned char *buffer, size_t size,
                           void **state);
/* The wrapper's fields of a serialized state (offsets from its start), where ModelData starts in it, and
 * the name of the field (or padding) that holds byte `offset` of a state: for the test programs that
 * print the layout (fmu_src/tests/state_fields.c) and for the refusals. */
const StateField *stateHeaderFields(size_t *count);
size_t stateModelDataOffset(void);
void stateFieldName(size_t offset, char *name, size_t len);

#endif
