/* flexfmu FMI 2.0 runtime: binaries/linux64/<modelIdentifier>.so of every FMU that `flexfmu build`
 * builds.
 *
 * runtime.h (shared with the FMI 3.0 runtime, runtime3.c) starts or borrows the Python the model
 * runs in and makes, for each fmi2Instantiate, a flexfmu.fmi.instance.Instance over the model's
 * slave; every FMI call is one call into it. Messages reach the importer's logger with every '%'
 * escaped (its message is a printf format) and with a category, Warning and worse always, the rest
 * when logging is on. A call during which the model logged an error returns at least fmi2Error,
 * and the instance stays whole: the importer may free it, or restore a saved state.
 *
 * Every function of fmi2Functions.h is here. Model Exchange is there for a model that declares
 * continuous states (flexfmu/fmi/continuous.py; fmi2Instantiate of a Model Exchange instance of any
 * other: NULL, with the reason). Directional and input/output derivatives and asynchronous steps
 * are not supported: they return fmi2Error with a logged message.
 */
#define _GNU_SOURCE
#include "fmi2Functions.h"

#define FLEXFMU_FMI 2
#define RUNTIME_NAME "flexfmu FMI 2.0"
#define INSTANCE_FIELDS                                                                      \
    fmi2CallbackFunctions callbacks; /* the importer's */                                    \
    int tolerance_defined, stop_defined; /* fmi2SetupExperiment's, for fmi2EnterInitializationMode */ \
    double tolerance, start, stop;
#include "runtime.h"

static const char *CATEGORY[] = {"logAll", "logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal"};

/* The importer's logger takes a printf format: pass the message as a format with no arguments and
 * every '%' doubled, so that printf-style loggers print it as it is and loggers that cannot read
 * variadic arguments (ctypes-based ones such as fmpy's) still get the whole text. */
static void log_to(const fmi2CallbackFunctions *callbacks, const char *name, int status, const char *category,
                   const char *message) {
    if (callbacks->logger == NULL) return;
    if (category == NULL || category[0] == '\0')
        category = (status >= 0 && status <= STATUS_FATAL) ? CATEGORY[status] : "logAll";
    const char *text = message ? message : "";
    size_t n = strlen(text), extra = 0;
    for (size_t i = 0; i < n; i++) extra += text[i] == '%';
    char *escaped = malloc(n + extra + 1);
    if (escaped == NULL) return;
    char *out = escaped;
    for (size_t i = 0; i < n; i++) {
        *out++ = text[i];
        if (text[i] == '%') *out++ = '%';
    }
    *out = '\0';
    callbacks->logger(callbacks->componentEnvironment, name, (fmi2Status)status, category, escaped);
    free(escaped);
}

static void say(Instance *c, int status, const char *category, const char *message) {
    if (status >= fmi2Warning || c->logging_on) log_to(&c->callbacks, c->name, status, category, message);
}

/* ---- inquire, instantiate, free --------------------------------------------------------------- */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    (void)nCategories, (void)categories;
    if (c == NULL) return fmi2Error;
    ((Instance *)c)->logging_on = loggingOn;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    fmi2CallbackFunctions none = {0};
    const fmi2CallbackFunctions *callbacks = functions ? functions : &none;
    const char *why = fmuType != fmi2CoSimulation && fmuType != fmi2ModelExchange ? "fmuType is neither fmi2ModelExchange nor fmi2CoSimulation"
                      : fmuResourceLocation == NULL ? "this FMU needs its resources: fmuResourceLocation is NULL"
                      : !ready() ? (load_error[0] ? load_error : RUNTIME_NAME ": no Python")
                                 : NULL;
    if (why) {
        log_to(callbacks, instanceName, fmi2Fatal, "logStatusFatal", why);
        return NULL;
    }
    Instance *c = new_instance(instanceName, loggingOn);
    if (c == NULL) return NULL;
    c->callbacks = *callbacks;
    return make_instance(c, fmuResourceLocation, visible, fmuGUID, 0, fmuType == fmi2ModelExchange) ? c : NULL;
}

void fmi2FreeInstance(fmi2Component c) {
    if (c) free_instance((Instance *)c);
}

/* ---- life cycle ------------------------------------------------------------------------------ */
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    Instance *i = (Instance *)c;
    if (i == NULL) return fmi2Error;
    i->tolerance_defined = toleranceDefined ? 1 : 0;
    i->stop_defined = stopTimeDefined ? 1 : 0;
    i->tolerance = tolerance;
    i->start = startTime;
    i->stop = stopTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance *i = (Instance *)c;
    if (i == NULL) return fmi2Error;
    return (fmi2Status)enter_initialization(i, i->tolerance_defined, i->tolerance, i->start, i->stop_defined, i->stop);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    return (fmi2Status)call_simple((Instance *)c, "exit_initialization_mode");
}

fmi2Status fmi2Terminate(fmi2Component c) { return (fmi2Status)call_simple((Instance *)c, "terminate"); }

fmi2Status fmi2Reset(fmi2Component c) {
    return (fmi2Status)reset((Instance *)c);
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentCommunicationPoint) {
    (void)noSetFMUStatePriorToCurrentCommunicationPoint;
    if (c == NULL) return fmi2Error;
    int ok = 0;
    return (fmi2Status)do_step((Instance *)c, currentCommunicationPoint, communicationStepSize, &ok);
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    return (fmi2Status)not_here((Instance *)c, "fmi2CancelStep (every step finishes before fmi2DoStep returns)");
}

/* ---- values ---------------------------------------------------------------------------------- */
static int store_bool(PyObj *o, void *values, size_t i) {
    int v = py.is_true(o);
    ((fmi2Boolean *)values)[i] = v == 1;
    return v < 0;
}
static PyObj *make_bool(const void *values, size_t i) { return py.bool_from(((const fmi2Boolean *)values)[i] ? 1 : 0); }

#define GETTER(fname, ctype, direct, store, keep)                                                   \
    fmi2Status fname(fmi2Component c, const fmi2ValueReference vr[], size_t n, ctype values[]) {    \
        if (c == NULL) return fmi2Error;                                                            \
        return (fmi2Status)read_values((Instance *)c, direct, DIRECT[direct], vr, n, values, store, keep); \
    }

GETTER(fmi2GetReal, fmi2Real, GET_REAL, store_double, 0)
GETTER(fmi2GetInteger, fmi2Integer, GET_INTEGER, store_int32, 0)
GETTER(fmi2GetBoolean, fmi2Boolean, GET_BOOLEAN, store_bool, 0)
GETTER(fmi2GetString, fmi2String, GET_STRING, store_string, 1) /* valid until the next call */

#define SETTER(fname, ctype, direct, make)                                                                 \
    fmi2Status fname(fmi2Component c, const fmi2ValueReference vr[], size_t n, const ctype values[]) {     \
        if (c == NULL) return fmi2Error;                                                                   \
        return (fmi2Status)write_values((Instance *)c, direct, DIRECT[direct], vr, n, values, make);       \
    }

SETTER(fmi2SetReal, fmi2Real, SET_REAL, make_double)
SETTER(fmi2SetInteger, fmi2Integer, SET_INTEGER, make_int32)
SETTER(fmi2SetBoolean, fmi2Boolean, SET_BOOLEAN, make_bool)
SETTER(fmi2SetString, fmi2String, SET_STRING, make_string)

/* ---- state ----------------------------------------------------------------------------------- */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    return (fmi2Status)get_state((Instance *)c, FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    return (fmi2Status)set_state((Instance *)c, FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    return (fmi2Status)free_state((Instance *)c, FMUstate);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    return (fmi2Status)state_size((Instance *)c, FMUstate, size);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    return (fmi2Status)serialize_state((Instance *)c, FMUstate, serializedState, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    return (fmi2Status)deserialize_state((Instance *)c, serializedState, size, FMUstate);
}

/* ---- status of a step ------------------------------------------------------------------------- */
/* Steps are never asynchronous: an importer asks after a Discard whether to stop, and where. */
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    if (c == NULL || value == NULL) return fmi2Error;
    if (s != fmi2Terminated) return fmi2Discard;
    *value = fmi2False; /* the model never asks to end the simulation */
    return fmi2OK;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    Instance *i = (Instance *)c;
    if (i == NULL || value == NULL) return fmi2Error;
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    GIL_BEGIN;
    PyObj *got = NULL;
    int status = call(i, "last_successful_time", py.tuple_new(0), &got);
    if (got) {
        *value = py.float_as(got);
        py.decref(got);
    }
    GIL_END;
    return (fmi2Status)status;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s, (void)value;
    return c == NULL ? fmi2Error : fmi2Discard; /* no step is ever pending */
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s, (void)value;
    return c == NULL ? fmi2Error : fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s, (void)value;
    return c == NULL ? fmi2Error : fmi2Discard;
}

/* ---- Model Exchange -------------------------------------------------------------------------- */
/* The Instance's `method` returning a list of `n` floats, stored in out[] (n == 0: nothing to do). */
static fmi2Status reals_out(fmi2Component c, const char *method, fmi2Real out[], size_t n) {
    Instance *i = (Instance *)c;
    if (i == NULL || (n > 0 && out == NULL)) return fmi2Error;
    if (n == 0) return fmi2OK;
    GIL_BEGIN;
    PyObj *got = NULL;
    int status = call(i, method, py.tuple_new(0), &got);
    if (got && py.list_size(got) == (ssize_t)n) {
        for (size_t k = 0; k < n; k++)
            if (store_double(py.list_get(got, (ssize_t)k), out, k)) {
                status = unstorable(i, method, (uint32_t)k);
                break;
            }
    } else if (got) {
        char message[512];
        snprintf(message, sizeof message, "%s: %s: the FMU has %zd values, the call asked for %zu", i->name, method,
                 py.list_size(got), n);
        say(i, STATUS_ERROR, "logStatusError", message);
        status = STATUS_ERROR;
    }
    if (got) py.decref(got);
    GIL_END;
    return (fmi2Status)status;
}

/* The Instance's `method` returning a list: its first `n` items read as booleans into flags[], and
 * where `last` is given, item n as a float into *last. */
static int flags_out(Instance *i, const char *method, int flags[], size_t n, double *last) {
    PyObj *got = NULL;
    int status = call(i, method, py.tuple_new(0), &got);
    if (got && py.list_size(got) >= (ssize_t)n + (last != NULL)) {
        for (size_t k = 0; k < n; k++) flags[k] = py.is_true(py.list_get(got, (ssize_t)k)) == 1;
        if (last) *last = py.float_as(py.list_get(got, (ssize_t)n));
    } else if (status < STATUS_ERROR) {
        status = python_failed(i, method);
    }
    if (got) py.decref(got);
    return status;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    Instance *i = (Instance *)c;
    if (i == NULL) return fmi2Error;
    GIL_BEGIN;
    int status = call(i, "set_time", args1(py.float_from(time)), NULL);
    GIL_END;
    return (fmi2Status)status;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    Instance *i = (Instance *)c;
    if (i == NULL || (nx > 0 && x == NULL)) return fmi2Error;
    GIL_BEGIN;
    PyObj *list = py.list_new((ssize_t)nx);
    for (size_t k = 0; list && k < nx; k++) py.list_set(list, (ssize_t)k, py.float_from(x[k]));
    int status = list ? call(i, "set_continuous_states", args1(list), NULL) : python_failed(i, "set_continuous_states");
    GIL_END;
    return (fmi2Status)status;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    return reals_out(c, "get_continuous_states", x, nx);
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    return reals_out(c, "get_derivatives", derivatives, nx);
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    return reals_out(c, "get_nominals", x_nominal, nx);
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    return reals_out(c, "get_event_indicators", eventIndicators, ni);
}

fmi2Status fmi2EnterEventMode(fmi2Component c) { return (fmi2Status)call_simple((Instance *)c, "enter_event_mode"); }

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    return (fmi2Status)call_simple((Instance *)c, "enter_continuous_time_mode");
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    Instance *i = (Instance *)c;
    if (i == NULL || info == NULL) return fmi2Error;
    int f[5] = {0};
    double next = 0.0;
    GIL_BEGIN;
    int status = flags_out(i, "new_discrete_states", f, 5, &next);
    GIL_END;
    info->newDiscreteStatesNeeded = f[0];
    info->terminateSimulation = f[1];
    info->nominalsOfContinuousStatesChanged = f[2];
    info->valuesOfContinuousStatesChanged = f[3];
    info->nextEventTimeDefined = f[4];
    info->nextEventTime = next;
    return (fmi2Status)status;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint;
    Instance *i = (Instance *)c;
    if (i == NULL || enterEventMode == NULL || terminateSimulation == NULL) return fmi2Error;
    int f[2] = {0};
    GIL_BEGIN;
    int status = flags_out(i, "completed_integrator_step", f, 2, NULL);
    GIL_END;
    *enterEventMode = f[0];
    *terminateSimulation = f[1];
    return (fmi2Status)status;
}

/* ---- what this FMU does not do ----------------------------------------------------------------- */
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    return (fmi2Status)not_here((Instance *)c, "a directional derivative");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    return (fmi2Status)not_here((Instance *)c, "input derivatives (canInterpolateInputs is false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    return (fmi2Status)not_here((Instance *)c, "output derivatives (maxOutputDerivativeOrder is 0)");
}
