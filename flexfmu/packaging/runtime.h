/* flexfmu: the part of an FMU's binary that both FMI versions share (runtime2.c for FMI 2.0,
 * runtime3.c for FMI 3.0, each of which includes this file once).
 *
 * It starts or borrows the Python the model runs in (python_host.h), imports the FMU's entry module
 * (resources/slavemodule.txt names it) and, for each instantiation, makes an Instance of
 * flexfmu.fmi.instance (FMI 2.0) or flexfmu.fmi.fmi3 (FMI 3.0) over a new slave of the model. Every
 * FMI call is then one call of a method of that object, or of the slave's own on the hot path
 * (get, set, step), under the interpreter's lock; the messages the model logged during it go to the
 * importer's logger (Warning and worse always, the rest when logging is on), and the worst of their
 * statuses is the call's status.
 *
 * The including runtime defines, before the #include: FLEXFMU_FMI (2 or 3), RUNTIME_NAME (for
 * messages) and INSTANCE_FIELDS (its logger and its own state); after it, say(), which hands one
 * message to its importer's logger. Statuses are the FMI ones, numbered alike in both versions.
 */
#ifndef FLEXFMU_RUNTIME_H
#define FLEXFMU_RUNTIME_H
#include <stdbool.h>
#include <stdint.h>

#include "python_host.h"

#if !defined(FLEXFMU_FMI) || !defined(RUNTIME_NAME) || !defined(INSTANCE_FIELDS)
#error "define FLEXFMU_FMI, RUNTIME_NAME and INSTANCE_FIELDS before including runtime.h"
#endif

enum { STATUS_OK = 0, STATUS_WARNING = 1, STATUS_DISCARD = 2, STATUS_ERROR = 3, STATUS_FATAL = 4 };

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
    PyObj *(*call_none)(PyObj *);
    PyObj *(*call_one)(PyObj *, PyObj *);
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
static PyObj *boot = NULL; /* the globals of BOOT's module (in sys.modules): its instantiate() */

#define LOOKUP(field, name)                                                                       \
    if ((*(void **)&py.field = dlsym(RTLD_DEFAULT, name)) == NULL) {                              \
        snprintf(load_error, sizeof load_error, RUNTIME_NAME ": the Python C API lacks %s", name); \
        return;                                                                                   \
    }

/* Import the entry module and return its model's slave class made into an Instance. `resources` is
 * a path (FMI 3.0) or a file: URI (FMI 2.0); `token` the instantiationToken or the guid. It is run
 * once per process (and per version of this text), in a module of its own that every FMU's binary
 * shares, and it keeps nothing per FMU loaded: a process that loads FMUs from fresh folders again
 * and again does not grow. The first folder of an entry module stays on sys.path; a later
 * folder's copy of the same module (the same build) is not imported again. */
static const char *BOOT =
    "import importlib, json, os, sys\n"
    "last_token = [None, None]\n"
    "def instantiate(resources, identifier, instance_name, visible, token, event_mode_used, fmi, model_exchange):\n"
    "    if fmi == 2:\n"
    "        from urllib.parse import unquote\n"
    "        if not resources.startswith('file:'):\n"
    "            raise ValueError(f'fmuResourceLocation {resources!r} is not a file: URI: give file:///path/to/resources')\n"
    "        path = resources[5:]\n"
    "        if path.startswith('//'):  # file://host/path, the host empty or localhost\n"
    "            path = '/' + path[2:].partition('/')[2]\n"
    "        resources = unquote(path)\n"
    "    resources = resources.rstrip('/') or '/'\n"
    "    name = 'instantiationToken' if fmi == 3 else 'guid'\n"
    "    if last_token[0] != resources:\n"
    "        with open(os.path.join(resources, 'flexfmu_build.json')) as f:\n"
    "            last_token[:] = [resources, json.load(f).get(name)]\n"
    "    if token != last_token[1]:\n"
    "        raise ValueError(f'{name} {token!r} is not this FMU\\'s {last_token[1]!r}: '\n"
    "                         f'give the {name} of its modelDescription.xml (the FMU and its description differ)')\n"
    "    with open(os.path.join(resources, 'slavemodule.txt')) as f:\n"
    "        entry = f.read().strip()\n"
    "    if entry not in sys.modules and resources not in sys.path:\n"
    "        sys.path.insert(0, resources)\n"
    "    slave_class = getattr(importlib.import_module(entry), identifier)\n"
    "    base = next(c for c in slave_class.__mro__ if c.__name__ == 'ModelSlave')\n"
    "    package = base.__module__.rsplit('.fmi.', 1)[0]\n"
    "    if fmi == 3:\n"
    "        return importlib.import_module(package + '.fmi.fmi3').Instance(\n"
    "            slave_class, instance_name, resources, visible, event_mode_used)\n"
    "    if model_exchange:\n"
    "        return importlib.import_module(package + '.fmi.continuous').ModelExchangeInstance(\n"
    "            slave_class, instance_name, resources, visible)\n"
    "    return importlib.import_module(package + '.fmi.instance').Instance(slave_class, instance_name, resources, visible)\n";

static void load(void) {
    if (!python_ready()) return;
    LOOKUP(gil_ensure, "PyGILState_Ensure")
    LOOKUP(gil_release, "PyGILState_Release")
    LOOKUP(run_string, "PyRun_StringFlags")
    LOOKUP(dict_new, "PyDict_New")
    LOOKUP(dict_get, "PyDict_GetItemString")
    LOOKUP(get_attr, "PyObject_GetAttrString")
    LOOKUP(call, "PyObject_Call")
    LOOKUP(call_none, "PyObject_CallNoArgs")
    LOOKUP(call_one, "PyObject_CallOneArg")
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
    PyObj *(*module_dict)(void) = NULL, *(*module_new)(const char *) = NULL, *(*globals_of)(PyObj *) = NULL;
    int (*dict_set)(PyObj *, const char *, PyObj *) = NULL;
    *(void **)&module_dict = dlsym(RTLD_DEFAULT, "PyImport_GetModuleDict");
    *(void **)&module_new = dlsym(RTLD_DEFAULT, "PyModule_New");
    *(void **)&globals_of = dlsym(RTLD_DEFAULT, "PyModule_GetDict");
    *(void **)&dict_set = dlsym(RTLD_DEFAULT, "PyDict_SetItemString");
    if (!module_dict || !module_new || !globals_of || !dict_set) {
        snprintf(load_error, sizeof load_error, RUNTIME_NAME ": the Python C API lacks the module functions");
        return;
    }
    /* BOOT's module: one per process and text, named by a hash of the text */
    unsigned long hash = 5381;
    for (const char *p = BOOT; *p; p++) hash = hash * 33 + (unsigned char)*p;
    char name[64];
    snprintf(name, sizeof name, "_flexfmu_runtime_%08lx", hash & 0xffffffffUL);
    python_thread_state();
    int gil = py.gil_ensure();
    PyObj *modules = module_dict(); /* borrowed */
    PyObj *module = modules ? py.dict_get(modules, name) : NULL; /* borrowed */
    if (module) {
        boot = globals_of(module);
        if (boot) py.incref(boot); /* kept by this library: a reference, no memory */
        loaded = boot != NULL;
    } else if ((module = module_new(name)) != NULL) {
        boot = globals_of(module);
        if (boot) py.incref(boot);
        PyObj *done = boot ? py.run_string(BOOT, 257 /* Py_file_input */, boot, boot, NULL) : NULL;
        if (done) {
            py.decref(done);
            loaded = dict_set(modules, name, module) == 0;
        }
        py.decref(module);
    }
    if (!loaded) {
        snprintf(load_error, sizeof load_error, RUNTIME_NAME ": cannot define its loader");
        py.err_clear();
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
enum {
    GET_REAL,
    GET_INTEGER,
    GET_BOOLEAN,
    GET_STRING,
    SET_REAL,
    SET_INTEGER,
    SET_BOOLEAN,
    SET_STRING,
    DO_STEP,
    READER,
    WRITER,
    N_DIRECT
};
static const char *DIRECT[N_DIRECT] = {"get_real",    "get_integer", "get_boolean", "get_string",
                                       "set_real",    "set_integer", "set_boolean", "set_string",
                                       "do_step",     "reader",      "writer"};
static const char *KIND[SET_STRING + 1] = {"Real", "Integer", "Boolean", "String",
                                           "Real", "Integer", "Boolean", "String"};

/* A reader or writer the slave made for one list of value references (ModelSlave.reader/writer):
 * an importer reads and writes the same few lists on every step, and a kept plan spares building
 * the list of references and looking up their variables at each call. */
#define PLAN_REFS 8
#define N_PLANS 64
#define N_METHODS 16
typedef struct {
    int which; /* GET_REAL ... SET_STRING */
    size_t n;
    uint32_t vr[PLAN_REFS];
    PyObj *fn;
} Plan;

typedef struct {
    PyObj *instance;         /* the flexfmu.fmi Instance */
    PyObj *direct[N_DIRECT]; /* bound methods of its slave */
    PyObj *queue;            /* the slave's log queue: a list, empty when the model said nothing */
    long time_ref;           /* the value reference of time (FMI 3.0), or -1 */
    PyObj *strings;          /* the last string get's values, alive until the next one */
    Plan plans[N_PLANS];
    int n_plans;
    struct {
        const char *name; /* a string literal of a call site: compared by address */
        PyObj *bound;
    } methods[N_METHODS]; /* the Instance's methods called so far */
    int n_methods;
    char *name;
    int logging_on;
    INSTANCE_FIELDS
} Instance;

typedef struct {
    PyObj *bytes; /* the slave's state */
} State;

/* The runtime's: hand one message to the importer's logger (Warning and worse always). */
static void say(Instance *c, int status, const char *category, const char *message);

/* The Python exception now raised, logged with status Error (and cleared). */
static int python_failed(Instance *c, const char *what) {
    PyObj *type = NULL, *value = NULL, *trace = NULL;
    py.err_fetch(&type, &value, &trace);
    PyObj *text = value ? py.object_str(value) : NULL;
    const char *s = text ? py.str_as(text) : NULL;
    char message[4096];
    snprintf(message, sizeof message, "%s: %s failed: %s", c->name, what, s ? s : "unknown Python error");
    if (s == NULL) py.err_clear();
    say(c, STATUS_ERROR, "logStatusError", message);
    if (text) py.decref(text);
    if (type) py.decref(type);
    if (value) py.decref(value);
    if (trace) py.decref(trace);
    return STATUS_ERROR;
}

/* A value the model gave for `vr` that the type of the call cannot hold (an Integer beyond 32 bits,
 * a Real that is no number), logged with status Error and the Python error, if any, cleared. */
static int unstorable(Instance *c, const char *what, uint32_t vr) {
    char message[512];
    if (py.err_occurred() != NULL) {
        snprintf(message, sizeof message, "%s of value reference %u", what, vr);
        return python_failed(c, message);
    }
    snprintf(message, sizeof message, "%s: %s: value reference %u: the model's value is out of the range of a 32-bit integer",
             c->name, what, vr);
    say(c, STATUS_ERROR, "logStatusError", message);
    return STATUS_ERROR;
}

/* Hand the slave's messages to the logger; the worst of their statuses (OK if none). */
static int pass_logs(Instance *c) {
    if (c->queue && py.list_size(c->queue) == 0) return STATUS_OK; /* the usual case: one C call */
    PyObj *method = py.get_attr(c->instance, "logs");
    PyObj *args = method ? py.tuple_new(0) : NULL;
    PyObj *logs = args ? py.call(method, args, NULL) : NULL;
    if (args) py.decref(args);
    if (method) py.decref(method);
    if (logs == NULL) return python_failed(c, "reading the model's messages");
    int worst = STATUS_OK;
    for (ssize_t i = 0; i < py.list_size(logs); i++) {
        PyObj *entry = py.list_get(logs, i);
        int status = (int)py.long_as(py.tuple_get(entry, 0));
        if (status > STATUS_FATAL) status = STATUS_OK; /* pythonfmu's Pending: no status of a finished call */
        if (status > worst) worst = status;
        say(c, status, py.str_as(py.tuple_get(entry, 1)), py.str_as(py.tuple_get(entry, 2)));
    }
    py.decref(logs);
    return worst;
}

/* The status of a call named `what` that returned `value` (NULL: Python raised): Error if Python
 * raised, else the worst the model logged; *result gets `value` (NULL if no result is wanted). */
static int finished(Instance *c, PyObj *value, const char *what, PyObj **result) {
    int status = value ? STATUS_OK : python_failed(c, what);
    int logged = pass_logs(c);
    if (logged > status) status = logged;
    if (value && result) *result = value;
    else if (value) py.decref(value);
    return status;
}

/* Call `callable` with `args` (a new tuple, taken; NULL: building it failed), named `what` in
 * messages; *result gets the return value (a new reference) or is left NULL. */
static int call_with(Instance *c, PyObj *callable, const char *what, PyObj *args, PyObj **result) {
    if (result) *result = NULL;
    if (args == NULL || callable == NULL) {
        if (args) py.decref(args);
        return python_failed(c, what);
    }
    PyObj *value = py.call(callable, args, NULL);
    py.decref(args);
    return finished(c, value, what, result);
}

/* The same through the Instance's `method` (bound once: Event Mode's calls come every tick). */
static int call(Instance *c, const char *method, PyObj *args, PyObj **result) {
    for (int i = 0; i < c->n_methods; i++)
        if (c->methods[i].name == method) return call_with(c, c->methods[i].bound, method, args, result);
    PyObj *bound = py.get_attr(c->instance, method);
    int status = call_with(c, bound, method, args, result);
    if (bound && c->n_methods < N_METHODS) {
        c->methods[c->n_methods].name = method;
        c->methods[c->n_methods++].bound = bound;
    } else if (bound) {
        py.decref(bound);
    }
    return status;
}

/* The same through the slave's own method `which` (a cached bound method). */
static int call_direct(Instance *c, int which, PyObj *args, PyObj **result) {
    return call_with(c, c->direct[which], DIRECT[which], args, result);
}

static void unbind(Instance *c) {
    for (int i = 0; i < c->n_plans; i++) py.decref(c->plans[i].fn);
    c->n_plans = 0;
    for (int i = 0; i < N_DIRECT; i++) {
        if (c->direct[i]) py.decref(c->direct[i]);
        c->direct[i] = NULL;
    }
    if (c->queue) py.decref(c->queue);
    c->queue = NULL;
}

/* Cache the slave's methods and log queue (again after a reset, which makes a new slave). */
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

static PyObj *refs_tuple(const uint32_t vr[], size_t n) {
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

static PyObj *optional_float(int defined, double value) {
    if (defined) return py.float_from(value);
    py.incref(py.none);
    return py.none;
}

/* Each host thread keeps one Python thread state (python_host.h), so that the lock's Ensure/Release
 * pairs do not make and destroy one per call on a thread Python does not know. */
#define GIL_BEGIN          \
    python_thread_state(); \
    int gil_ = py.gil_ensure()
#define GIL_END py.gil_release(gil_)

/* Refuse a call this FMU does not support, with a logged message; Error. */
static int not_here(Instance *c, const char *what) {
    if (c == NULL) return STATUS_ERROR;
    char message[512];
    snprintf(message, sizeof message, "%s: %s is not supported by this FMU (" RUNTIME_NAME " co-simulation)", c->name,
             what);
    say(c, STATUS_ERROR, "logStatusError", message);
    return STATUS_ERROR;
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

/* A new instance named `name`, its runtime fields zero for the caller to fill before make_instance. */
static Instance *new_instance(const char *name, int logging_on) {
    Instance *c = calloc(1, sizeof *c);
    if (c == NULL) return NULL;
    c->name = strdup(name ? name : "");
    if (c->name == NULL) {
        free(c);
        return NULL;
    }
    c->logging_on = logging_on;
    return c;
}

static void free_instance(Instance *c) {
    if (c->instance) {
        GIL_BEGIN;
        if (c->strings) py.decref(c->strings);
        unbind(c);
        for (int i = 0; i < c->n_methods; i++) py.decref(c->methods[i].bound);
        py.decref(c->instance);
        GIL_END;
    }
    free(c->name);
    free(c);
}

/* Make the Python Instance of `c` (ready() was true), of Model Exchange where `model_exchange` (FMI 2.0;
 * the model must declare continuous states); 1, or 0 with the reason logged and `c` freed. */
static int make_instance(Instance *c, const char *resources, int visible, const char *token, int event_mode_used,
                         int model_exchange) {
    char identifier[512];
    own_identifier(identifier, sizeof identifier);
    GIL_BEGIN;
    PyObj *make = py.dict_get(boot, "instantiate"); /* borrowed */
    PyObj *args = py.tuple_new(8);
    if (args) {
        py.tuple_set(args, 0, py.str_from(resources));
        py.tuple_set(args, 1, py.str_from(identifier));
        py.tuple_set(args, 2, py.str_from(c->name));
        py.tuple_set(args, 3, py.bool_from(visible));
        py.tuple_set(args, 4, py.str_from(token ? token : ""));
        py.tuple_set(args, 5, py.bool_from(event_mode_used));
        py.tuple_set(args, 6, py.long_from(FLEXFMU_FMI));
        py.tuple_set(args, 7, py.bool_from(model_exchange));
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
        free_instance(c);
        return 0;
    }
    return 1;
}

/* ---- the calls both versions have ---------------------------------------------------------- */
/* A method of the Instance without arguments. */
static int call_simple(Instance *c, const char *method) {
    if (c == NULL) return STATUS_ERROR;
    GIL_BEGIN;
    int status = call(c, method, py.tuple_new(0), NULL);
    GIL_END;
    return status;
}

static int enter_initialization(Instance *c, int tolerance_defined, double tolerance, double start_time,
                                int stop_time_defined, double stop_time) {
    if (c == NULL) return STATUS_ERROR;
    GIL_BEGIN;
    PyObj *args = py.tuple_new(3);
    if (args) {
        py.tuple_set(args, 0, py.float_from(start_time));
        py.tuple_set(args, 1, optional_float(stop_time_defined, stop_time));
        py.tuple_set(args, 2, optional_float(tolerance_defined, tolerance));
    }
    int status = call(c, "enter_initialization_mode", args, NULL);
    GIL_END;
    return status;
}

static int reset(Instance *c) {
    if (c == NULL) return STATUS_ERROR;
    GIL_BEGIN;
    int status = call(c, "reset", py.tuple_new(0), NULL);
    bind(c); /* the new slave's */
    GIL_END;
    return status;
}

/* A step of the slave; *ok: it succeeded. A step refused without a message of Discard or worse is
 * an Error. */
static int do_step(Instance *c, double current_time, double step_size, int *ok) {
    GIL_BEGIN;
    PyObj *done = NULL;
    int status = call_direct(c, DO_STEP, args2(py.float_from(current_time), py.float_from(step_size)), &done);
    *ok = done ? py.is_true(done) == 1 : 0;
    if (done) py.decref(done);
    GIL_END;
    if (!*ok && status < STATUS_DISCARD) status = STATUS_ERROR;
    return status;
}

static int has_time(Instance *c, const uint32_t vr[], size_t n) {
    for (size_t i = 0; i < n; i++)
        if ((long)vr[i] == c->time_ref) return 1;
    return 0;
}

/* The kept plan of `which` for these value references, made now if there is none (NULL if it
 * cannot be kept: too many references, too many plans, or the slave made none). */
static PyObj *plan(Instance *c, int which, const uint32_t vr[], size_t n) {
    if (n > PLAN_REFS) return NULL;
    for (int i = 0; i < c->n_plans; i++) {
        Plan *p = &c->plans[i];
        if (p->which == which && p->n == n && memcmp(p->vr, vr, n * sizeof vr[0]) == 0) return p->fn;
    }
    int make = which <= GET_STRING ? READER : WRITER;
    if (c->n_plans == N_PLANS || c->direct[make] == NULL) return NULL;
    PyObj *args = py.tuple_new(2);
    if (args == NULL) return NULL;
    py.tuple_set(args, 0, py.str_from(KIND[which]));
    py.tuple_set(args, 1, refs_tuple(vr, n));
    PyObj *fn = py.call(c->direct[make], args, NULL);
    py.decref(args);
    if (fn == NULL) {
        py.err_clear(); /* the plain call will say why */
        return NULL;
    }
    Plan *p = &c->plans[c->n_plans++];
    p->which = which;
    p->n = n;
    memcpy(p->vr, vr, n * sizeof vr[0]);
    p->fn = fn;
    return fn;
}

/* Read `n` values through the slave's method `direct` (the Instance's `method` when time is among
 * them), by its kept plan where it has one; `store` puts item i of the returned list. `keep`: the
 * values live in the returned list (strings), kept until the next such read. */
static int read_values(Instance *c, int direct, const char *method, const uint32_t vr[], size_t n, void *values,
                       int (*store)(PyObj *, void *, size_t), int keep) {
    if (n == 0) return STATUS_OK;
    GIL_BEGIN;
    PyObj *got = NULL;
    int status, timed = has_time(c, vr, n);
    PyObj *fn = timed ? NULL : plan(c, direct, vr, n);
    if (fn) status = finished(c, py.call_none(fn), method, &got);
    else {
        PyObj *refs = args1(refs_tuple(vr, n));
        status = timed ? call(c, method, refs, &got) : call_direct(c, direct, refs, &got);
    }
    if (got && py.list_size(got) == (ssize_t)n) {
        for (size_t i = 0; i < n; i++)
            if (store(py.list_get(got, (ssize_t)i), values, i)) {
                status = unstorable(c, method, vr[i]);
                break;
            }
        if (keep && status < STATUS_ERROR) {
            if (c->strings) py.decref(c->strings);
            c->strings = got;
            got = NULL;
        }
    } else if (status < STATUS_ERROR) {
        status = python_failed(c, method);
    }
    if (got) py.decref(got);
    GIL_END;
    return status;
}

/* Write `n` values through the slave's method `direct` (the Instance's `method` when time is among
 * them), by its kept plan where it has one; `make` makes item i of the list it is given. */
static int write_values(Instance *c, int direct, const char *method, const uint32_t vr[], size_t n,
                        const void *values, PyObj *(*make)(const void *, size_t)) {
    if (n == 0) return STATUS_OK;
    GIL_BEGIN;
    PyObj *list = py.list_new((ssize_t)n);
    for (size_t i = 0; list && i < n; i++) py.list_set(list, (ssize_t)i, make(values, i));
    int status, timed = has_time(c, vr, n);
    PyObj *fn = (list == NULL || timed) ? NULL : plan(c, direct, vr, n);
    if (fn) {
        status = finished(c, py.call_one(fn, list), method, NULL);
        py.decref(list);
    } else {
        PyObj *args = list ? args2(refs_tuple(vr, n), list) : NULL;
        status = !args ? python_failed(c, method) : timed ? call(c, method, args, NULL) : call_direct(c, direct, args, NULL);
    }
    GIL_END;
    return status;
}

/* The stores: item `o` into values[i]; nonzero when it is no value of that type (a Python error
 * may be set: unstorable names it). */
static int store_double(PyObj *o, void *values, size_t i) {
    double v = py.float_as(o);
    ((double *)values)[i] = v;
    return v == -1.0 && py.err_occurred() != NULL;
}
static int store_int32(PyObj *o, void *values, size_t i) {
    long v = py.long_as(o);
    if ((v == -1 && py.err_occurred() != NULL) || v < INT32_MIN || v > INT32_MAX) return 1;
    ((int32_t *)values)[i] = (int32_t)v;
    return 0;
}
static int store_string(PyObj *o, void *values, size_t i) {
    const char *s = py.str_as(o);
    ((const char **)values)[i] = s;
    return s == NULL;
}
static PyObj *make_double(const void *values, size_t i) { return py.float_from(((const double *)values)[i]); }
static PyObj *make_int32(const void *values, size_t i) { return py.long_from((long)((const int32_t *)values)[i]); }
static PyObj *make_string(const void *values, size_t i) {
    const char *s = ((const char *const *)values)[i];
    return py.str_from(s ? s : "");
}

/* ---- state ----------------------------------------------------------------------------------- */
static int get_state(Instance *c, void **state) {
    if (c == NULL || state == NULL) return STATUS_ERROR;
    GIL_BEGIN;
    PyObj *bytes = NULL;
    int status = call(c, "get_state", py.tuple_new(0), &bytes);
    State *s = *state ? (State *)*state : NULL;
    if (bytes && s) { /* overwrite the state given */
        py.decref(s->bytes);
        s->bytes = bytes;
    } else if (bytes) {
        s = calloc(1, sizeof *s);
        if (s) s->bytes = bytes;
        else py.decref(bytes);
        *state = s;
    }
    GIL_END;
    return bytes ? status : (status < STATUS_ERROR ? STATUS_ERROR : status);
}

static int set_state(Instance *c, void *state) {
    if (c == NULL || state == NULL) return STATUS_ERROR;
    GIL_BEGIN;
    PyObj *bytes = ((State *)state)->bytes;
    py.incref(bytes);
    int status = call(c, "set_state", args1(bytes), NULL);
    GIL_END;
    return status;
}

static int free_state(Instance *c, void **state) {
    if (c == NULL || state == NULL) return STATUS_ERROR;
    State *s = (State *)*state;
    if (s) {
        GIL_BEGIN;
        py.decref(s->bytes);
        GIL_END;
        free(s);
    }
    *state = NULL;
    return STATUS_OK;
}

static int state_size(Instance *c, void *state, size_t *size) {
    if (c == NULL || state == NULL || size == NULL) return STATUS_ERROR;
    GIL_BEGIN;
    char *data = NULL;
    ssize_t length = 0;
    int failed = py.bytes_as(((State *)state)->bytes, &data, &length);
    GIL_END;
    if (failed) return STATUS_ERROR;
    *size = (size_t)length;
    return STATUS_OK;
}

static int serialize_state(Instance *c, void *state, char out[], size_t size) {
    if (c == NULL || state == NULL) return STATUS_ERROR;
    GIL_BEGIN;
    char *data = NULL;
    ssize_t length = 0;
    int failed = py.bytes_as(((State *)state)->bytes, &data, &length);
    if (!failed && (size_t)length <= size) memcpy(out, data, (size_t)length);
    GIL_END;
    if (failed) return STATUS_ERROR;
    return (size_t)length <= size ? STATUS_OK : not_here(c, "a serialization buffer smaller than the state");
}

static int deserialize_state(Instance *c, const char in[], size_t size, void **state) {
    if (c == NULL || state == NULL) return STATUS_ERROR;
    State *s = calloc(1, sizeof *s);
    if (s == NULL) return STATUS_ERROR;
    GIL_BEGIN;
    s->bytes = py.bytes_from(in, (ssize_t)size);
    GIL_END;
    if (s->bytes == NULL) {
        free(s);
        return STATUS_ERROR;
    }
    *state = s;
    return STATUS_OK;
}
#endif
