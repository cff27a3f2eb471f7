/* flexfmu FMI 3.0 runtime: binaries/x86_64-linux/<modelIdentifier>.so of every FMU that
 * `flexfmu build --fmi 3` builds.
 *
 * runtime.h (shared with the FMI 2.0 runtime, runtime2.c) starts or borrows the Python the model
 * runs in and makes, for each fmi3InstantiateCoSimulation, a flexfmu.fmi.fmi3.Instance over the
 * model's slave; every FMI call is one call into it.
 *
 * Every function of fmi3Functions.h is here. A sampled model's FMU has event mode and one input
 * clock, its sample clock (flexfmu/fmi/fmi3.py says what a tick does). Those of Model Exchange,
 * Scheduled Execution, configuration mode, derivatives, the clock functions an input clock of
 * fixed interval has no use for, and the types no flexfmu model declares return fmi3Error with a
 * logged message (the instantiation functions: NULL); an empty call (no value references) of an
 * unused type returns fmi3OK.
 */
#define _GNU_SOURCE
#include "fmi3Functions.h"

#define FLEXFMU_FMI 3
#define RUNTIME_NAME "flexfmu FMI 3.0"
#define INSTANCE_FIELDS                                                   \
    fmi3InstanceEnvironment env;                                          \
    fmi3LogMessageCallback logger;                                        \
    int event_mode_used;                                                  \
    int in_event_mode; /* fmi3DoStep is refused in Event Mode */         \
    int ticked; /* a clock set in this Event Mode, its instant not run */ \
    int category_on[5]; /* CATEGORY[i] logged (i: the message's status) */
#include "runtime.h"

/* The LogCategories of the FMU's modelDescription.xml (flexfmu/packaging/model_description3.py),
 * indexed by the status of the message logged in each. */
static const char *CATEGORY[] = {"logInfo", "logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal"};
#define N_CATEGORIES 5

/* A message logged in the category of its status, if that category is on (the model's own category
 * names, pythonfmu's, are not the FMU's declared ones). */
static void say(Instance *c, int status, const char *category, const char *message) {
    (void)category;
    int i = (status >= fmi3OK && status <= fmi3Fatal) ? status : 0;
    if (c->logger && c->category_on[i]) c->logger(c->env, (fmi3Status)status, CATEGORY[i], message);
}

/* ---- inquire, instantiate, free --------------------------------------------------------------- */
const char *fmi3GetVersion(void) { return fmi3Version; }

/* nCategories 0: every category on or off; else the ones named, each of this FMU's LogCategories
 * (an unknown name is an Error, and nothing is changed). */
fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    Instance *c = (Instance *)instance;
    if (c == NULL) return fmi3Error;
    int chosen[N_CATEGORIES] = {0};
    for (size_t k = 0; k < nCategories; k++) {
        int found = -1;
        for (int i = 0; i < N_CATEGORIES && categories && categories[k]; i++)
            if (strcmp(categories[k], CATEGORY[i]) == 0) found = i;
        if (found < 0) {
            char message[512];
            snprintf(message, sizeof message,
                     "%s: fmi3SetDebugLogging: %s is not a log category of this FMU: its categories are logInfo, "
                     "logStatusWarning, logStatusDiscard, logStatusError and logStatusFatal",
                     c->name, categories && categories[k] ? categories[k] : "NULL");
            say(c, fmi3Error, NULL, message);
            return fmi3Error;
        }
        chosen[found] = 1;
    }
    for (int i = 0; i < N_CATEGORIES; i++)
        if (nCategories == 0 || chosen[i]) c->category_on[i] = loggingOn ? 1 : 0;
    c->logging_on = c->category_on[0];
    return fmi3OK;
}


static void refuse(fmi3String name, fmi3InstanceEnvironment env, fmi3LogMessageCallback logger, const char *why) {
    if (logger) logger(env, fmi3Error, "logStatusError", why);
    (void)name;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    refuse(instanceName, instanceEnvironment, logMessage, "this FMU is for co-simulation only: no Model Exchange");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible,
                                               fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    (void)clockUpdate, (void)lockPreemption, (void)unlockPreemption;
    refuse(instanceName, instanceEnvironment, logMessage, "this FMU is for co-simulation only: no Scheduled Execution");
    return NULL;
}


fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)earlyReturnAllowed, (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables, (void)intermediateUpdate;
    if (resourcePath == NULL) {
        refuse(instanceName, instanceEnvironment, logMessage, "this FMU needs its resources: resourcePath is NULL");
        return NULL;
    }
    if (!ready()) {
        refuse(instanceName, instanceEnvironment, logMessage, load_error[0] ? load_error : RUNTIME_NAME ": no Python");
        return NULL;
    }
    Instance *c = new_instance(instanceName, loggingOn);
    if (c == NULL) return NULL;
    c->env = instanceEnvironment;
    c->logger = logMessage;
    c->category_on[0] = loggingOn ? 1 : 0; /* logInfo with debug logging; the status categories always */
    for (int i = 1; i < N_CATEGORIES; i++) c->category_on[i] = 1;
    c->event_mode_used = eventModeUsed ? 1 : 0;
    return make_instance(c, resourcePath, visible, instantiationToken, eventModeUsed, 0) ? c : NULL;
}

void fmi3FreeInstance(fmi3Instance instance) {
    if (instance) free_instance((Instance *)instance);
}

/* ---- life cycle ------------------------------------------------------------------------------ */
fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    return (fmi3Status)enter_initialization((Instance *)instance, toleranceDefined, tolerance, startTime,
                                            stopTimeDefined, stopTime);
}

fmi3Status fmi3Terminate(fmi3Instance instance) { return (fmi3Status)call_simple((Instance *)instance, "terminate"); }

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    Instance *c = (Instance *)instance;
    fmi3Status status = (fmi3Status)call_simple(c, "exit_initialization_mode");
    if (c && status <= fmi3Warning) c->in_event_mode = c->event_mode_used; /* initialization ends in Event Mode */
    return status;
}

/* ---- event mode and the sample clock ---------------------------------------------------------- */
/* The modes are kept here, in C: entering and leaving Event Mode, and an fmi3UpdateDiscreteStates
 * with no clock set, cost no call into Python; a tick costs two, fmi3SetClock (which opens the
 * sample instant) and fmi3UpdateDiscreteStates (which runs it). */
static fmi3Status refused(Instance *c, const char *call, const char *why) {
    char message[512];
    snprintf(message, sizeof message, "%s: %s: %s", c->name, call, why);
    say(c, fmi3Error, "logStatusError", message);
    return fmi3Error;
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    Instance *c = (Instance *)instance;
    if (c == NULL) return fmi3Error;
    if (!c->event_mode_used)
        return refused(c, "fmi3EnterEventMode",
                       "the instance was made with eventModeUsed false: instantiate it with eventModeUsed true");
    if (c->in_event_mode)
        return refused(c, "fmi3EnterEventMode",
                       "the instance is in Event Mode already (initialization ends there): call fmi3EnterStepMode");
    c->in_event_mode = 1;
    c->ticked = 0;
    return fmi3OK;
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    Instance *c = (Instance *)instance;
    if (c == NULL) return fmi3Error;
    if (!c->in_event_mode) return refused(c, "fmi3EnterStepMode", "the instance is not in Event Mode");
    c->in_event_mode = 0;
    c->ticked = 0;
    return fmi3OK;
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    Instance *c = (Instance *)instance;
    if (c == NULL) return fmi3Error;
    if (!c->in_event_mode) return refused(c, "fmi3UpdateDiscreteStates", "the instance is not in Event Mode");
    fmi3Status status = fmi3OK;
    int need = 0, terminate = 0, defined = 0;
    double next = 0.0;
    if (c->ticked) { /* the instant the clock opened runs now; a failed one has logged its error */
        c->ticked = 0;
        GIL_BEGIN;
        PyObj *got = NULL;
        status = call(c, "update_discrete_states", py.tuple_new(0), &got);
        if (got) {
            need = py.is_true(py.tuple_get(got, 0)) == 1;
            terminate = py.is_true(py.tuple_get(got, 1)) == 1;
            defined = py.is_true(py.tuple_get(got, 2)) == 1;
            next = py.float_as(py.tuple_get(got, 3));
            py.decref(got);
        }
        GIL_END;
    }
    if (discreteStatesNeedUpdate) *discreteStatesNeedUpdate = need;
    if (terminateSimulation) *terminateSimulation = terminate;
    if (nominalsOfContinuousStatesChanged) *nominalsOfContinuousStatesChanged = false;
    if (valuesOfContinuousStatesChanged) *valuesOfContinuousStatesChanged = false;
    if (nextEventTimeDefined) *nextEventTimeDefined = defined;
    if (nextEventTime) *nextEventTime = next;
    return status;
}

/* In Event Mode only; the instance checks the value references and opens the sample instant
 * (its result: whether it opened one). */
fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3Clock values[]) {
    Instance *c = (Instance *)instance;
    if (c == NULL) return fmi3Error;
    if (n == 0) return fmi3OK;
    if (!c->in_event_mode) return refused(c, "fmi3SetClock", "sample_clock is set in Event Mode only");
    GIL_BEGIN;
    PyObj *list = py.list_new((ssize_t)n), *got = NULL;
    for (size_t i = 0; list && i < n; i++) py.list_set(list, (ssize_t)i, py.bool_from(values[i] ? 1 : 0));
    fmi3Status status = call(c, "set_clock", list ? args2(refs_tuple(vr, n), list) : NULL, &got);
    if (got) {
        if (py.is_true(got) == 1) c->ticked = 1;
        py.decref(got);
    }
    GIL_END;
    return status;
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3Clock values[]) {
    Instance *c = (Instance *)instance;
    if (c == NULL) return fmi3Error;
    if (n == 0) return fmi3OK;
    GIL_BEGIN;
    PyObj *got = NULL;
    fmi3Status status = call(c, "get_clock", args1(refs_tuple(vr, n)), &got);
    for (size_t i = 0; got && i < n && i < (size_t)py.list_size(got); i++)
        values[i] = py.is_true(py.list_get(got, (ssize_t)i)) == 1;
    if (got) py.decref(got);
    GIL_END;
    return status;
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                                  fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[]) {
    Instance *c = (Instance *)instance;
    if (c == NULL) return fmi3Error;
    if (n == 0) return fmi3OK;
    GIL_BEGIN;
    PyObj *got = NULL;
    fmi3Status status = call(c, "get_interval_decimal", args1(refs_tuple(vr, n)), &got);
    for (size_t i = 0; got && i < n && i < (size_t)py.list_size(got); i++) {
        PyObj *pair = py.list_get(got, (ssize_t)i);
        intervals[i] = py.float_as(py.tuple_get(pair, 0));
        qualifiers[i] = (fmi3IntervalQualifier)py.long_as(py.tuple_get(pair, 1));
    }
    if (got) py.decref(got);
    GIL_END;
    return status;
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3Float64 shifts[]) {
    Instance *c = (Instance *)instance;
    if (c == NULL) return fmi3Error;
    if (n == 0) return fmi3OK;
    GIL_BEGIN;
    PyObj *got = NULL;
    fmi3Status status = call(c, "get_shift_decimal", args1(refs_tuple(vr, n)), &got);
    for (size_t i = 0; got && i < n && i < (size_t)py.list_size(got); i++)
        shifts[i] = py.float_as(py.list_get(got, (ssize_t)i));
    if (got) py.decref(got);
    GIL_END;
    return status;
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    Instance *c = (Instance *)instance;
    fmi3Status status = (fmi3Status)reset(c);
    if (c) c->in_event_mode = c->ticked = 0;
    return status;
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded,
                      fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    (void)noSetFMUStatePriorToCurrentPoint;
    Instance *c = (Instance *)instance;
    if (c == NULL) return fmi3Error;
    if (eventHandlingNeeded) *eventHandlingNeeded = false;
    if (terminateSimulation) *terminateSimulation = false;
    if (earlyReturn) *earlyReturn = false;
    if (lastSuccessfulTime) *lastSuccessfulTime = currentCommunicationPoint;
    if (c->in_event_mode) {
        say(c, fmi3Error, "logStatusError", "fmi3DoStep in Event Mode: call fmi3EnterStepMode first");
        return fmi3Error;
    }
    int ok = 0;
    fmi3Status status = (fmi3Status)do_step(c, currentCommunicationPoint, communicationStepSize, &ok);
    if (lastSuccessfulTime)
        *lastSuccessfulTime = ok ? currentCommunicationPoint + communicationStepSize : currentCommunicationPoint;
    return status;
}

/* ---- values ---------------------------------------------------------------------------------- */
static fmi3Status counts_agree(Instance *c, size_t nRefs, size_t nValues) {
    if (nRefs == nValues) return fmi3OK;
    char message[256];
    snprintf(message, sizeof message, "%s: %zu value references but room for %zu values: every variable is a scalar",
             c->name, nRefs, nValues);
    say(c, fmi3Error, "logStatusError", message);
    return fmi3Error;
}

static int store_bool(PyObj *o, void *values, size_t i) {
    int v = py.is_true(o);
    ((fmi3Boolean *)values)[i] = v == 1;
    return v < 0;
}
static PyObj *make_bool(const void *values, size_t i) { return py.bool_from(((const fmi3Boolean *)values)[i] ? 1 : 0); }

#define GETTER(fname, ctype, method, direct, store, keep)                                                \
    fmi3Status fname(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, ctype values[],     \
                     size_t nValues) {                                                                   \
        Instance *c = (Instance *)instance;                                                              \
        if (c == NULL || counts_agree(c, n, nValues) != fmi3OK) return fmi3Error;                       \
        return (fmi3Status)read_values(c, direct, method, vr, n, values, store, keep);                   \
    }

GETTER(fmi3GetFloat64, fmi3Float64, "get_float64", GET_REAL, store_double, 0)
GETTER(fmi3GetInt32, fmi3Int32, "get_int32", GET_INTEGER, store_int32, 0)
GETTER(fmi3GetBoolean, fmi3Boolean, "get_boolean", GET_BOOLEAN, store_bool, 0)
GETTER(fmi3GetString, fmi3String, "get_string", GET_STRING, store_string, 1) /* valid until the next call */

#define SETTER(fname, ctype, method, direct, make)                                                        \
    fmi3Status fname(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const ctype values[], \
                     size_t nValues) {                                                                    \
        Instance *c = (Instance *)instance;                                                               \
        if (c == NULL || counts_agree(c, n, nValues) != fmi3OK) return fmi3Error;                        \
        return (fmi3Status)write_values(c, direct, method, vr, n, values, make);                          \
    }

SETTER(fmi3SetFloat64, fmi3Float64, "set_float64", SET_REAL, make_double)
SETTER(fmi3SetInt32, fmi3Int32, "set_int32", SET_INTEGER, make_int32)
SETTER(fmi3SetBoolean, fmi3Boolean, "set_boolean", SET_BOOLEAN, make_bool)
SETTER(fmi3SetString, fmi3String, "set_string", SET_STRING, make_string)

/* The types no flexfmu model declares. */
#define UNUSED_TYPE(fname, ctype, qualifier, tname)                                                       \
    fmi3Status fname(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, qualifier ctype values[], \
                     size_t nValues) {                                                                    \
        (void)vr, (void)values, (void)nValues;                                                            \
        return n == 0 ? fmi3OK : (fmi3Status)not_here((Instance *)instance, "a variable of type " tname);                         \
    }

UNUSED_TYPE(fmi3GetFloat32, fmi3Float32, , "Float32")
UNUSED_TYPE(fmi3GetInt8, fmi3Int8, , "Int8")
UNUSED_TYPE(fmi3GetUInt8, fmi3UInt8, , "UInt8")
UNUSED_TYPE(fmi3GetInt16, fmi3Int16, , "Int16")
UNUSED_TYPE(fmi3GetUInt16, fmi3UInt16, , "UInt16")
UNUSED_TYPE(fmi3GetUInt32, fmi3UInt32, , "UInt32")
UNUSED_TYPE(fmi3GetInt64, fmi3Int64, , "Int64")
UNUSED_TYPE(fmi3GetUInt64, fmi3UInt64, , "UInt64")
UNUSED_TYPE(fmi3SetFloat32, fmi3Float32, const, "Float32")
UNUSED_TYPE(fmi3SetInt8, fmi3Int8, const, "Int8")
UNUSED_TYPE(fmi3SetUInt8, fmi3UInt8, const, "UInt8")
UNUSED_TYPE(fmi3SetInt16, fmi3Int16, const, "Int16")
UNUSED_TYPE(fmi3SetUInt16, fmi3UInt16, const, "UInt16")
UNUSED_TYPE(fmi3SetUInt32, fmi3UInt32, const, "UInt32")
UNUSED_TYPE(fmi3SetInt64, fmi3Int64, const, "Int64")
UNUSED_TYPE(fmi3SetUInt64, fmi3UInt64, const, "UInt64")

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, size_t valueSizes[],
                         fmi3Binary values[], size_t nValues) {
    (void)vr, (void)valueSizes, (void)values, (void)nValues;
    return n == 0 ? fmi3OK : (fmi3Status)not_here((Instance *)instance, "a variable of type Binary");
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues) {
    (void)vr, (void)valueSizes, (void)values, (void)nValues;
    return n == 0 ? fmi3OK : (fmi3Status)not_here((Instance *)instance, "a variable of type Binary");
}

/* ---- state ----------------------------------------------------------------------------------- */
fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    return (fmi3Status)get_state((Instance *)instance, FMUState);
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    return (fmi3Status)set_state((Instance *)instance, FMUState);
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    return (fmi3Status)free_state((Instance *)instance, FMUState);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    return (fmi3Status)state_size((Instance *)instance, FMUState, size);
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size) {
    return (fmi3Status)serialize_state((Instance *)instance, FMUState, (char *)serializedState, size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState) {
    return (fmi3Status)deserialize_state((Instance *)instance, (const char *)serializedState, size, FMUState);
}

/* ---- what this FMU does not do ----------------------------------------------------------------- */
#define FIXED_CLOCK "the fraction or setting of a clock's interval or shift (its interval is fixed: fmi3GetIntervalDecimal)"
#define NOT_HERE(fname, params, what) \
    fmi3Status fname params { return (fmi3Status)not_here((Instance *)instance, what); }

NOT_HERE(fmi3EnterConfigurationMode, (fmi3Instance instance), "configuration mode")
NOT_HERE(fmi3ExitConfigurationMode, (fmi3Instance instance), "configuration mode")
NOT_HERE(fmi3EvaluateDiscreteStates, (fmi3Instance instance), "fmi3EvaluateDiscreteStates (Model Exchange)")
NOT_HERE(fmi3GetIntervalFraction,
         (fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3UInt64 counters[],
          fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[]),
         FIXED_CLOCK)
NOT_HERE(fmi3GetShiftFraction,
         (fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3UInt64 counters[],
          fmi3UInt64 resolutions[]),
         FIXED_CLOCK)
NOT_HERE(fmi3SetIntervalDecimal,
         (fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3Float64 intervals[]), FIXED_CLOCK)
NOT_HERE(fmi3SetIntervalFraction,
         (fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 counters[],
          const fmi3UInt64 resolutions[]),
         FIXED_CLOCK)
NOT_HERE(fmi3SetShiftDecimal,
         (fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3Float64 shifts[]), FIXED_CLOCK)
NOT_HERE(fmi3SetShiftFraction,
         (fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 counters[],
          const fmi3UInt64 resolutions[]),
         FIXED_CLOCK)
NOT_HERE(fmi3GetNumberOfVariableDependencies,
         (fmi3Instance instance, fmi3ValueReference valueReference, size_t *nDependencies),
         "variable dependencies at run time (they are in modelDescription.xml)")
NOT_HERE(fmi3GetVariableDependencies,
         (fmi3Instance instance, fmi3ValueReference dependent, size_t elementIndicesOfDependent[],
          fmi3ValueReference independents[], size_t elementIndicesOfIndependents[],
          fmi3DependencyKind dependencyKinds[], size_t nDependencies),
         "variable dependencies at run time (they are in modelDescription.xml)")
NOT_HERE(fmi3GetDirectionalDerivative,
         (fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
          const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
          fmi3Float64 sensitivity[], size_t nSensitivity),
         "a directional derivative")
NOT_HERE(fmi3GetAdjointDerivative,
         (fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
          const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
          fmi3Float64 sensitivity[], size_t nSensitivity),
         "an adjoint derivative")
NOT_HERE(fmi3GetOutputDerivatives,
         (fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3Int32 orders[],
          fmi3Float64 values[], size_t nValues),
         "output derivatives")
NOT_HERE(fmi3ActivateModelPartition,
         (fmi3Instance instance, fmi3ValueReference clockReference, fmi3Float64 activationTime),
         "Scheduled Execution")
NOT_HERE(fmi3EnterContinuousTimeMode, (fmi3Instance instance), "Model Exchange")
NOT_HERE(fmi3CompletedIntegratorStep,
         (fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *enterEventMode,
          fmi3Boolean *terminateSimulation),
         "Model Exchange")
NOT_HERE(fmi3SetTime, (fmi3Instance instance, fmi3Float64 time), "Model Exchange")
NOT_HERE(fmi3SetContinuousStates,
         (fmi3Instance instance, const fmi3Float64 continuousStates[], size_t nContinuousStates), "Model Exchange")
NOT_HERE(fmi3GetContinuousStateDerivatives,
         (fmi3Instance instance, fmi3Float64 derivatives[], size_t nContinuousStates), "Model Exchange")
NOT_HERE(fmi3GetEventIndicators, (fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators),
         "Model Exchange")
NOT_HERE(fmi3GetContinuousStates, (fmi3Instance instance, fmi3Float64 continuousStates[], size_t nContinuousStates),
         "Model Exchange")
NOT_HERE(fmi3GetNominalsOfContinuousStates,
         (fmi3Instance instance, fmi3Float64 nominals[], size_t nContinuousStates), "Model Exchange")
NOT_HERE(fmi3GetNumberOfEventIndicators, (fmi3Instance instance, size_t *nEventIndicators), "Model Exchange")
NOT_HERE(fmi3GetNumberOfContinuousStates, (fmi3Instance instance, size_t *nContinuousStates), "Model Exchange")
