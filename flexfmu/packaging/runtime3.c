/* flexfmu FMI 3.0 runtime: binaries/linux64/<modelIdentifier>.so of every FMU that
 * `flexfmu build --fmi 3` builds.
 *
 * It starts or borrows the Python the model runs in (python_host.h, shared with the FMI 2.0 loader
 * shim), imports the FMU's entry module (resources/slavemodule.txt names it) and, for each
 * fmi3InstantiateCoSimulation, makes a flexfmu.fmi.fmi3.Instance over the model's slave. Every FMI
 * call is then one call of a method of that object, under the interpreter's lock; the messages the
 * model logged during it go to the importer's logger (Warning and worse always, the rest when
 * logging is on), and the worst of their statuses is the call's status.
 *
 * Every function of fmi3Functions.h is here. A sampled model's FMU has event mode and one input
 * clock, its sample clock (flexfmu/fmi/fmi3.py says what a tick does). Those of Model Exchange,
 * Scheduled Execution, configuration mode, derivatives, the clock functions an input clock of
 * fixed interval has no use for, and the types no flexfmu model declares return fmi3Error with a
 * logged message (the instantiation functions: NULL); an empty call (no value references) of an
 * unused type returns fmi3OK.
 */
#define _GNU_SOURCE
#include <stdbool.h>
#include <stdint.h>

#include "fmi3Functions.h"
#include "python_host.h"

typedef struct _object PyObj; /* PyObject, used through the functions below only */

/* The Python C API, looked up once the interpreter is there (the FMU links nothing of Python). */
static struct {
    int (*gil_ensure)(void);
    void (*gil_release)(int);
    PyObj *(*run_string)(const char *, int, PyObj *, PyObj *, void *);
    PyObj *(*dict_new)(void);
    PyObj *(*dict_get)(PyObj *, const char *);
    PyObj *(*get_attr)(PyObj *, const char *);
    PyObj *(*call)(PyObj *, PyObj *, PyObj *);
    PyObj *(*tuple_new)(ssize_t);
    int (*tuple_set)(PyObj *, ssize_t, PyObj *);
    PyObj *(*list_new)(ssize_t);
    int (*list_set)(PyObj *, ssize_t, PyObj *);
    ssize_t (*list_size)(PyObj *);
    PyObj *(*list_get)(PyObj *, ssize_t);
    PyObj *(*tuple_get)(PyObj *, ssize_t);
    PyObj *(*long_from)(long);
    long (*long_as)(PyObj *);
    PyObj *(*float_from)(double);
    double (*float_as)(PyObj *);
    PyObj *(*bool_from)(long);
    int (*is_true)(PyObj *);
    PyObj *(*str_from)(const char *);
    const char *(*str_as)(PyObj *);
    PyObj *(*bytes_from)(const char *, ssize_t);
    int (*bytes_as)(PyObj *, char **, ssize_t *);
    PyObj *(*object_str)(PyObj *);
    PyObj *(*err_occurred)(void);
    void (*err_fetch)(PyObj **, PyObj **, PyObj **);
    void (*err_clear)(void);
    void (*incref)(PyObj *);
    void (*decref)(PyObj *);
    PyObj *none;
} py;

static pthread_once_t load_once = PTHREAD_ONCE_INIT;
static int loaded = 0;
static PyObj *boot = NULL; /* the globals of BOOT: its instantiate() */

#define LOOKUP(field, name)                                                                        \
    if ((*(void **)&py.field = dlsym(RTLD_DEFAULT, name)) == NULL) {                               \
        snprintf(load_error, sizeof load_error, "flexfmu runtime: the Python C API lacks %s", name); \
        return;                                                                                    \
    }

/* Import the entry module and return its model's slave class made into an Instance. */
static const char *BOOT =
    "import importlib, json, os, sys\n"
    "tokens = {}\n"
    "def instantiate(resources, identifier, instance_name, visible, token, event_mode_used):\n"
    "    resources = resources.rstrip('/')\n"
    "    if resources not in tokens:\n"
    "        with open(os.path.join(resources, 'flexfmu_build.json')) as f:\n"
    "            tokens[resources] = json.load(f).get('instantiationToken')\n"
    "    if token != tokens[resources]:\n"
    "        raise ValueError(f'instantiationToken {token!r} is not this FMU\\'s {tokens[resources]!r}: '\n"
    "                         'give the token of its modelDescription.xml (the FMU and its description differ)')\n"
    "    with open(os.path.join(resources, 'slavemodule.txt')) as f:\n"
    "        entry = f.read().strip()\n"
    "    if resources not in sys.path:\n"
    "        sys.path.insert(0, resources)\n"
    "    slave_class = getattr(importlib.import_module(entry), identifier)\n"
    "    base = next(c for c in slave_class.__mro__ if c.__name__ == 'ModelSlave')\n"
    "    package = base.__module__.rsplit('.fmi.', 1)[0]\n"
    "    fmi3 = importlib.import_module(package + '.fmi.fmi3')\n"
    "    return fmi3.Instance(slave_class, instance_name, resources, visible, event_mode_used)\n";

static void load(void) {
    if (!python_ready()) return;
    LOOKUP(gil_ensure, "PyGILState_Ensure")
    LOOKUP(gil_release, "PyGILState_Release")
    LOOKUP(run_string, "PyRun_StringFlags")
    LOOKUP(dict_new, "PyDict_New")
    LOOKUP(dict_get, "PyDict_GetItemString")
    LOOKUP(get_attr, "PyObject_GetAttrString")
    LOOKUP(call, "PyObject_Call")
    LOOKUP(tuple_new, "PyTuple_New")
    LOOKUP(tuple_set, "PyTuple_SetItem")
    LOOKUP(list_new, "PyList_New")
    LOOKUP(list_set, "PyList_SetItem")
    LOOKUP(list_size, "PyList_Size")
    LOOKUP(list_get, "PyList_GetItem")
    LOOKUP(tuple_get, "PyTuple_GetItem")
    LOOKUP(long_from, "PyLong_FromLong")
    LOOKUP(long_as, "PyLong_AsLong")
    LOOKUP(float_from, "PyFloat_FromDouble")
    LOOKUP(float_as, "PyFloat_AsDouble")
    LOOKUP(bool_from, "PyBool_FromLong")
    LOOKUP(is_true, "PyObject_IsTrue")
    LOOKUP(str_from, "PyUnicode_FromString")
    LOOKUP(str_as, "PyUnicode_AsUTF8")
    LOOKUP(bytes_from, "PyBytes_FromStringAndSize")
    LOOKUP(bytes_as, "PyBytes_AsStringAndSize")
    LOOKUP(object_str, "PyObject_Str")
    LOOKUP(err_occurred, "PyErr_Occurred")
    LOOKUP(err_fetch, "PyErr_Fetch")
    LOOKUP(err_clear, "PyErr_Clear")
    LOOKUP(incref, "Py_IncRef")
    LOOKUP(decref, "Py_DecRef")
    LOOKUP(none, "_Py_NoneStruct")
    python_thread_state();
    int gil = py.gil_ensure();
    boot = py.dict_new();
    PyObj *done = boot ? py.run_string(BOOT, 257 /* Py_file_input */, boot, boot, NULL) : NULL;
    if (done == NULL) {
        snprintf(load_error, sizeof load_error, "flexfmu runtime: cannot define its loader");
        py.err_clear();
    } else {
        py.decref(done);
        loaded = 1;
    }
    py.gil_release(gil);
}

static int ready(void) {
    pthread_once(&load_once, load);
    if (loaded) python_thread_state();
    return loaded;
}

/* ---- instances ---------------------------------------------------------------------------- */
/* The slave's own methods, called directly on the hot path (the Instance's are for the rest). */
enum { GET_REAL, GET_INTEGER, GET_BOOLEAN, GET_STRING, SET_REAL, SET_INTEGER, SET_BOOLEAN, SET_STRING, DO_STEP, N_DIRECT };
static const char *DIRECT[N_DIRECT] = {"get_real",   "get_integer", "get_boolean", "get_string", "set_real",
                                       "set_integer", "set_boolean", "set_string",  "do_step"};

typedef struct {
    PyObj *instance;              /* flexfmu.fmi.fmi3.Instance */
    PyObj *direct[N_DIRECT];      /* bound methods of its slave */
    PyObj *queue;                 /* the slave's log queue: a list, empty when the model said nothing */
    long time_ref;                /* the value reference of time */
    PyObj *strings;               /* the last fmi3GetString's values, alive until the next call */
    char *name;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback logger;
    int logging_on;
    int event_mode_used;
    int in_event_mode; /* fmi3DoStep is refused in Event Mode */
} Instance;

typedef struct {
    PyObj *bytes; /* the slave's state */
} State;

static void say(Instance *c, fmi3Status status, const char *category, const char *message) {
    if (c->logger && (status >= fmi3Warning || c->logging_on)) c->logger(c->env, status, category, message);
}

/* The Python exception now raised, logged with status Error (and cleared). */
static fmi3Status python_failed(Instance *c, const char *what) {
    PyObj *type = NULL, *value = NULL, *trace = NULL;
    py.err_fetch(&type, &value, &trace);
    PyObj *text = value ? py.object_str(value) : NULL;
    const char *s = text ? py.str_as(text) : NULL;
    char message[4096];
    snprintf(message, sizeof message, "%s: %s failed: %s", c->name, what, s ? s : "unknown Python error");
    if (s == NULL) py.err_clear();
    say(c, fmi3Error, "logStatusError", message);
    if (text) py.decref(text);
    if (type) py.decref(type);
    if (value) py.decref(value);
    if (trace) py.decref(trace);
    return fmi3Error;
}

/* Hand the slave's messages to the logger; the worst of their statuses (OK if none). */
static fmi3Status pass_logs(Instance *c) {
    if (c->queue && py.list_size(c->queue) == 0) return fmi3OK; /* the usual case: one C call */
    PyObj *method = py.get_attr(c->instance, "logs");
    PyObj *args = method ? py.tuple_new(0) : NULL;
    PyObj *logs = args ? py.call(method, args, NULL) : NULL;
    if (args) py.decref(args);
    if (method) py.decref(method);
    if (logs == NULL) return python_failed(c, "reading the model's messages");
    fmi3Status worst = fmi3OK;
    for (ssize_t i = 0; i < py.list_size(logs); i++) {
        PyObj *entry = py.list_get(logs, i);
        fmi3Status status = (fmi3Status)py.long_as(py.tuple_get(entry, 0));
        if (status > fmi3Fatal) status = fmi3OK; /* pythonfmu's Pending: not an FMI 3.0 status */
        if (status > worst) worst = status;
        say(c, status, py.str_as(py.tuple_get(entry, 1)), py.str_as(py.tuple_get(entry, 2)));
    }
    py.decref(logs);
    return worst;
}

/* Call `method` of the instance with `args` (a new tuple, taken); *result gets the return value (a
 * new reference) or is left NULL. The call's status: Error if Python raised, else the worst logged. */
static fmi3Status call(Instance *c, const char *method, PyObj *args, PyObj **result) {
    if (result) *result = NULL;
    if (args == NULL) return python_failed(c, method);
    PyObj *bound = py.get_attr(c->instance, method);
    PyObj *value = bound ? py.call(bound, args, NULL) : NULL;
    py.decref(args);
    if (bound) py.decref(bound);
    fmi3Status status = value ? fmi3OK : python_failed(c, method);
    fmi3Status logged = pass_logs(c);
    if (logged > status) status = logged;
    if (value && result) *result = value;
    else if (value) py.decref(value);
    return status;
}

/* The same through the slave's own method `which` (a cached bound method). */
static fmi3Status call_direct(Instance *c, int which, PyObj *args, PyObj **result) {
    if (result) *result = NULL;
    if (args == NULL || c->direct[which] == NULL) {
        if (args) py.decref(args);
        return python_failed(c, DIRECT[which]);
    }
    PyObj *value = py.call(c->direct[which], args, NULL);
    py.decref(args);
    fmi3Status status = value ? fmi3OK : python_failed(c, DIRECT[which]);
    fmi3Status logged = pass_logs(c);
    if (logged > status) status = logged;
    if (value && result) *result = value;
    else if (value) py.decref(value);
    return status;
}

static void unbind(Instance *c) {
    for (int i = 0; i < N_DIRECT; i++) {
        if (c->direct[i]) py.decref(c->direct[i]);
        c->direct[i] = NULL;
    }
    if (c->queue) py.decref(c->queue);
    c->queue = NULL;
}

/* Cache the slave's methods and log queue (again after fmi3Reset, which makes a new slave). */
static void bind(Instance *c) {
    unbind(c);
    PyObj *slave = py.get_attr(c->instance, "slave");
    PyObj *ref = py.get_attr(c->instance, "time_ref");
    if (slave) {
        for (int i = 0; i < N_DIRECT; i++) c->direct[i] = py.get_attr(slave, DIRECT[i]);
        c->queue = py.get_attr(slave, "log_queue");
        py.decref(slave);
    }
    c->time_ref = ref ? py.long_as(ref) : -1;
    if (ref) py.decref(ref);
    if (py.err_occurred()) python_failed(c, "binding the slave's methods");
}

static int has_time(Instance *c, const fmi3ValueReference vr[], size_t n) {
    for (size_t i = 0; i < n; i++)
        if ((long)vr[i] == c->time_ref) return 1;
    return 0;
}

static PyObj *refs_tuple(const fmi3ValueReference vr[], size_t n) {
    PyObj *t = py.tuple_new((ssize_t)n);
    for (size_t i = 0; t && i < n; i++) py.tuple_set(t, (ssize_t)i, py.long_from((long)vr[i]));
    return t;
}

static PyObj *args1(PyObj *a) {
    PyObj *t = py.tuple_new(1);
    if (t) py.tuple_set(t, 0, a);
    return t;
}

static PyObj *args2(PyObj *a, PyObj *b) {
    PyObj *t = py.tuple_new(2);
    if (t) {
        py.tuple_set(t, 0, a);
        py.tuple_set(t, 1, b);
    }
    return t;
}

/* Each host thread keeps one Python thread state (python_host.h), so that the lock's Ensure/Release
 * pairs do not make and destroy one per call on a thread Python does not know. */
#define GIL_BEGIN     \
    python_thread_state(); \
    int gil_ = py.gil_ensure()
#define GIL_END py.gil_release(gil_)

static fmi3Status not_here(fmi3Instance instance, const char *what) {
    Instance *c = (Instance *)instance;
    if (c == NULL) return fmi3Error;
    char message[512];
    snprintf(message, sizeof message, "%s: %s is not supported by this FMU (flexfmu FMI 3.0 co-simulation)", c->name,
             what);
    say(c, fmi3Error, "logStatusError", message);
    return fmi3Error;
}

/* ---- inquire, instantiate, free --------------------------------------------------------------- */
const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    (void)nCategories;
    (void)categories;
    if (instance == NULL) return fmi3Error;
    ((Instance *)instance)->logging_on = loggingOn;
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

/* The model identifier: this file's name without ".so". */
static void own_identifier(char *out, size_t size) {
    Dl_info info;
    const char *file = (dladdr((void *)&own_identifier, &info) && info.dli_fname) ? info.dli_fname : "";
    const char *base = strrchr(file, '/');
    snprintf(out, size, "%s", base ? base + 1 : file);
    char *dot = strstr(out, ".so");
    if (dot) *dot = '\0';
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
        refuse(instanceName, instanceEnvironment, logMessage, load_error[0] ? load_error : "flexfmu runtime: no Python");
        return NULL;
    }
    Instance *c = calloc(1, sizeof *c);
    if (c == NULL) return NULL;
    c->name = strdup(instanceName ? instanceName : "");
    c->env = instanceEnvironment;
    c->logger = logMessage;
    c->logging_on = loggingOn;
    c->event_mode_used = eventModeUsed ? 1 : 0;
    char identifier[512];
    own_identifier(identifier, sizeof identifier);
    GIL_BEGIN;
    PyObj *make = py.dict_get(boot, "instantiate"); /* borrowed */
    PyObj *args = py.tuple_new(6);
    if (args) {
        py.tuple_set(args, 0, py.str_from(resourcePath));
        py.tuple_set(args, 1, py.str_from(identifier));
        py.tuple_set(args, 2, py.str_from(c->name));
        py.tuple_set(args, 3, py.bool_from(visible));
        py.tuple_set(args, 4, py.str_from(instantiationToken ? instantiationToken : ""));
        py.tuple_set(args, 5, py.bool_from(eventModeUsed));
    }
    c->instance = (make && args) ? py.call(make, args, NULL) : NULL;
    if (args) py.decref(args);
    if (c->instance == NULL) python_failed(c, "instantiation");
    else {
        bind(c);
        pass_logs(c);
    }
    GIL_END;
    if (c->instance == NULL) {
        free(c->name);
        free(c);
        return NULL;
    }
    return c;
}

void fmi3FreeInstance(fmi3Instance instance) {
    Instance *c = (Instance *)instance;
    if (c == NULL) return;
    GIL_BEGIN;
    if (c->strings) py.decref(c->strings);
    unbind(c);
    py.decref(c->instance);
    GIL_END;
    free(c->name);
    free(c);
}

/* ---- life cycle ------------------------------------------------------------------------------ */
fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    Instance *c = (Instance *)instance;
    if (c == NULL) return fmi3Error;
    GIL_BEGIN;
    PyObj *args = py.tuple_new(3);
    if (args) {
        py.tuple_set(args, 0, py.float_from(startTime));
        if (stopTimeDefined) py.tuple_set(args, 1, py.float_from(stopTime));
        else { py.incref(py.none); py.tuple_set(args, 1, py.none); }
        if (toleranceDefined) py.tuple_set(args, 2, py.float_from(tolerance));
        else { py.incref(py.none); py.tuple_set(args, 2, py.none); }
    }
    fmi3Status status = call(c, "enter_initialization_mode", args, NULL);
    GIL_END;
    return status;
}

#define SIMPLE(fname, method)                                        \
    fmi3Status fname(fmi3Instance instance) {                        \
        Instance *c = (Instance *)instance;                          \
        if (c == NULL) return fmi3Error;                             \
        GIL_BEGIN;                                                   \
        fmi3Status status = call(c, method, py.tuple_new(0), NULL);  \
        GIL_END;                                                     \
        return status;                                               \
    }

SIMPLE(fmi3Terminate, "terminate")

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    Instance *c = (Instance *)instance;
    if (c == NULL) return fmi3Error;
    GIL_BEGIN;
    fmi3Status status = call(c, "exit_initialization_mode", py.tuple_new(0), NULL);
    GIL_END;
    if (status <= fmi3Warning) c->in_event_mode = c->event_mode_used; /* initialization ends in Event Mode */
    return status;
}

/* ---- event mode and the sample clock ---------------------------------------------------------- */
static fmi3Status switch_mode(fmi3Instance instance, const char *method, int to_event_mode) {
    Instance *c = (Instance *)instance;
    if (c == NULL) return fmi3Error;
    GIL_BEGIN;
    fmi3Status status = call(c, method, py.tuple_new(0), NULL);
    GIL_END;
    if (status <= fmi3Warning) c->in_event_mode = to_event_mode;
    return status;
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) { return switch_mode(instance, "enter_event_mode", 1); }
fmi3Status fmi3EnterStepMode(fmi3Instance instance) { return switch_mode(instance, "enter_step_mode", 0); }

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    Instance *c = (Instance *)instance;
    if (c == NULL) return fmi3Error;
    GIL_BEGIN;
    PyObj *got = NULL;
    fmi3Status status = call(c, "update_discrete_states", py.tuple_new(0), &got);
    int need = 0, terminate = 0, defined = 0;
    double next = 0.0;
    if (got) {
        need = py.is_true(py.tuple_get(got, 0)) == 1;
        terminate = py.is_true(py.tuple_get(got, 1)) == 1;
        defined = py.is_true(py.tuple_get(got, 2)) == 1;
        next = py.float_as(py.tuple_get(got, 3));
        py.decref(got);
    }
    GIL_END;
    if (discreteStatesNeedUpdate) *discreteStatesNeedUpdate = need;
    if (terminateSimulation) *terminateSimulation = terminate;
    if (nominalsOfContinuousStatesChanged) *nominalsOfContinuousStatesChanged = false;
    if (valuesOfContinuousStatesChanged) *valuesOfContinuousStatesChanged = false;
    if (nextEventTimeDefined) *nextEventTimeDefined = defined;
    if (nextEventTime) *nextEventTime = next;
    return status;
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3Clock values[]) {
    Instance *c = (Instance *)instance;
    if (c == NULL) return fmi3Error;
    if (n == 0) return fmi3OK;
    GIL_BEGIN;
    PyObj *list = py.list_new((ssize_t)n);
    for (size_t i = 0; list && i < n; i++) py.list_set(list, (ssize_t)i, py.bool_from(values[i] ? 1 : 0));
    fmi3Status status = call(c, "set_clock", list ? args2(refs_tuple(vr, n), list) : NULL, NULL);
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
    if (c == NULL) return fmi3Error;
    GIL_BEGIN;
    fmi3Status status = call(c, "reset", py.tuple_new(0), NULL);
    bind(c); /* the new slave's */
    c->in_event_mode = 0;
    GIL_END;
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
    GIL_BEGIN;
    PyObj *done = NULL;
    fmi3Status status = call_direct(c, DO_STEP, args2(py.float_from(currentCommunicationPoint),
                                                      py.float_from(communicationStepSize)), &done);
    int ok = done ? py.is_true(done) == 1 : 0;
    if (done) py.decref(done);
    GIL_END;
    if (!ok && status < fmi3Discard) status = fmi3Error; /* refused without saying why: not a success */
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

/* Read `n` values of a type through `method`; `store` puts item i of the returned list. */
#define GETTER(fname, ctype, method, direct, convert)                                                  \
    fmi3Status fname(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, ctype values[],   \
                     size_t nValues) {                                                                 \
        Instance *c = (Instance *)instance;                                                            \
        if (c == NULL) return fmi3Error;                                                               \
        if (counts_agree(c, n, nValues) != fmi3OK) return fmi3Error;                                  \
        if (n == 0) return fmi3OK;                                                                     \
        GIL_BEGIN;                                                                                     \
        PyObj *got = NULL;                                                                             \
        PyObj *refs = args1(refs_tuple(vr, n));                                                        \
        fmi3Status status = has_time(c, vr, n) ? call(c, method, refs, &got)                           \
                                               : call_direct(c, direct, refs, &got);                   \
        if (got && py.list_size(got) == (ssize_t)n) {                                                  \
            for (size_t i = 0; i < n; i++) values[i] = (ctype)convert(py.list_get(got, (ssize_t)i));   \
        } else if (status < fmi3Error) {                                                               \
            status = python_failed(c, method);                                                         \
        }                                                                                              \
        if (got) py.decref(got);                                                                       \
        GIL_END;                                                                                       \
        return status;                                                                                 \
    }

static int truth(PyObj *o) { return py.is_true(o) == 1; }

GETTER(fmi3GetFloat64, fmi3Float64, "get_float64", GET_REAL, py.float_as)
GETTER(fmi3GetInt32, fmi3Int32, "get_int32", GET_INTEGER, py.long_as)
GETTER(fmi3GetBoolean, fmi3Boolean, "get_boolean", GET_BOOLEAN, truth)

fmi3Status fmi3GetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3String values[],
                         size_t nValues) {
    Instance *c = (Instance *)instance;
    if (c == NULL) return fmi3Error;
    if (counts_agree(c, n, nValues) != fmi3OK) return fmi3Error;
    if (n == 0) return fmi3OK;
    GIL_BEGIN;
    PyObj *got = NULL;
    fmi3Status status = call_direct(c, GET_STRING, args1(refs_tuple(vr, n)), &got);
    if (got && py.list_size(got) == (ssize_t)n) {
        for (size_t i = 0; i < n; i++) values[i] = py.str_as(py.list_get(got, (ssize_t)i));
        if (c->strings) py.decref(c->strings);
        c->strings = got; /* the values stay valid until the next fmi3GetString */
        got = NULL;
    } else if (status < fmi3Error) {
        status = python_failed(c, "get_string");
    }
    if (got) py.decref(got);
    GIL_END;
    return status;
}

#define SETTER(fname, ctype, method, direct, make)                                                        \
    fmi3Status fname(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const ctype values[], \
                     size_t nValues) {                                                                    \
        Instance *c = (Instance *)instance;                                                               \
        if (c == NULL) return fmi3Error;                                                                  \
        if (counts_agree(c, n, nValues) != fmi3OK) return fmi3Error;                                     \
        if (n == 0) return fmi3OK;                                                                        \
        GIL_BEGIN;                                                                                        \
        PyObj *list = py.list_new((ssize_t)n);                                                            \
        for (size_t i = 0; list && i < n; i++) py.list_set(list, (ssize_t)i, make(values[i]));            \
        PyObj *args = list ? args2(refs_tuple(vr, n), list) : NULL;                                       \
        fmi3Status status = !args             ? python_failed(c, method)                                  \
                            : has_time(c, vr, n) ? call(c, method, args, NULL)                            \
                                                 : call_direct(c, direct, args, NULL);                    \
        GIL_END;                                                                                          \
        return status;                                                                                    \
    }

static PyObj *from_bool(fmi3Boolean b) { return py.bool_from(b ? 1 : 0); }
static PyObj *from_int32(fmi3Int32 i) { return py.long_from((long)i); }
static PyObj *from_string(fmi3String s) { return py.str_from(s ? s : ""); }

SETTER(fmi3SetFloat64, fmi3Float64, "set_float64", SET_REAL, py.float_from)
SETTER(fmi3SetInt32, fmi3Int32, "set_int32", SET_INTEGER, from_int32)
SETTER(fmi3SetBoolean, fmi3Boolean, "set_boolean", SET_BOOLEAN, from_bool)
SETTER(fmi3SetString, fmi3String, "set_string", SET_STRING, from_string)

/* The types no flexfmu model declares. */
#define UNUSED_TYPE(fname, ctype, qualifier, tname)                                                       \
    fmi3Status fname(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, qualifier ctype values[], \
                     size_t nValues) {                                                                    \
        (void)vr, (void)values, (void)nValues;                                                            \
        return n == 0 ? fmi3OK : not_here(instance, "a variable of type " tname);                         \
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
    return n == 0 ? fmi3OK : not_here(instance, "a variable of type Binary");
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues) {
    (void)vr, (void)valueSizes, (void)values, (void)nValues;
    return n == 0 ? fmi3OK : not_here(instance, "a variable of type Binary");
}

/* ---- state ----------------------------------------------------------------------------------- */
fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    Instance *c = (Instance *)instance;
    if (c == NULL || FMUState == NULL) return fmi3Error;
    GIL_BEGIN;
    PyObj *bytes = NULL;
    fmi3Status status = call(c, "get_state", py.tuple_new(0), &bytes);
    State *s = *FMUState ? (State *)*FMUState : NULL;
    if (bytes && s) { /* overwrite the state given */
        py.decref(s->bytes);
        s->bytes = bytes;
    } else if (bytes) {
        s = calloc(1, sizeof *s);
        if (s) s->bytes = bytes;
        else py.decref(bytes);
        *FMUState = s;
    }
    GIL_END;
    return bytes ? status : (status < fmi3Error ? fmi3Error : status);
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    Instance *c = (Instance *)instance;
    if (c == NULL || FMUState == NULL) return fmi3Error;
    GIL_BEGIN;
    PyObj *bytes = ((State *)FMUState)->bytes;
    py.incref(bytes);
    fmi3Status status = call(c, "set_state", args1(bytes), NULL);
    GIL_END;
    return status;
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    if (instance == NULL || FMUState == NULL) return fmi3Error;
    State *s = (State *)*FMUState;
    if (s) {
        GIL_BEGIN;
        py.decref(s->bytes);
        GIL_END;
        free(s);
    }
    *FMUState = NULL;
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    if (instance == NULL || FMUState == NULL || size == NULL) return fmi3Error;
    GIL_BEGIN;
    char *data = NULL;
    ssize_t length = 0;
    int failed = py.bytes_as(((State *)FMUState)->bytes, &data, &length);
    GIL_END;
    if (failed) return fmi3Error;
    *size = (size_t)length;
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size) {
    if (instance == NULL || FMUState == NULL) return fmi3Error;
    GIL_BEGIN;
    char *data = NULL;
    ssize_t length = 0;
    int failed = py.bytes_as(((State *)FMUState)->bytes, &data, &length);
    if (!failed && (size_t)length <= size) memcpy(serializedState, data, (size_t)length);
    GIL_END;
    if (failed) return fmi3Error;
    return (size_t)length <= size ? fmi3OK : not_here(instance, "a serialization buffer smaller than the state");
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState) {
    if (instance == NULL || FMUState == NULL) return fmi3Error;
    State *s = calloc(1, sizeof *s);
    if (s == NULL) return fmi3Error;
    GIL_BEGIN;
    s->bytes = py.bytes_from((const char *)serializedState, (ssize_t)size);
    GIL_END;
    if (s->bytes == NULL) {
        free(s);
        return fmi3Error;
    }
    *FMUState = s;
    return fmi3OK;
}

/* ---- what this FMU does not do ----------------------------------------------------------------- */
#define FIXED_CLOCK "the fraction or setting of a clock's interval or shift (its interval is fixed: fmi3GetIntervalDecimal)"
#define NOT_HERE(fname, params, what) \
    fmi3Status fname params { return not_here(instance, what); }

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
