/* flexfmu loader shim: binaries/linux64/<modelIdentifier>.so of every FMU that flexfmu builds.
 *
 * pythonfmu's binary (shipped beside this file as libpythonfmu-export.so) leaves the Python C API
 * unresolved, so a host that links nothing of Python cannot load it. This shim, on first use:
 *   1. makes the Python C API globally visible: if the host already has it (a Python process), it
 *      is used as it is; otherwise the libpython the FMU was built against (FLEXFMU_LIBPYTHON) is
 *      loaded with RTLD_GLOBAL, so that extension modules such as numpy resolve against it too,
 *      and the interpreter is started (and never finalized, see load_real) pinned to the Python
 *      installation the FMU was built with: an isolated configuration whose home is that
 *      installation's prefix (FLEXFMU_PYTHON_HOME), so that neither the host's PATH (a python3 of
 *      another installation first on it), its current directory, PYTHONHOME, PYTHONPATH nor a
 *      user site directory decides which standard library is imported. A portable FMU
 *      (-DFLEXFMU_PORTABLE, `flexfmu build --portable`) carries that interpreter: its libpython
 *      beside this file and its home in the FMU's resources/python, with sys.path set to what is
 *      bundled there and nothing else. A host Python is used only if it is the version the FMU
 *      was built for;
 *   2. loads libpythonfmu-export.so from this file's directory and forwards every FMI 2.0 call to it.
 * It also makes errors visible: messages of status Warning and worse always reach the importer's
 * logger (pythonfmu drops them unless logging is on), with every '%' escaped so that a printf-style
 * logger prints the message as it is, and with a category even where pythonfmu gives none.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

/* Only for the layout of PyConfig and PyStatus: every Python function is looked up with dlsym,
 * since the shim must load in hosts that have no libpython loaded. */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#if !defined(FLEXFMU_LIBPYTHON) || !defined(FLEXFMU_PYTHON_VERSION)
#error "compile with -DFLEXFMU_LIBPYTHON=... -DFLEXFMU_PYTHON_VERSION=\"3.X.\" and, unless -DFLEXFMU_PORTABLE, -DFLEXFMU_PYTHON_HOME=... -DFLEXFMU_PYTHON_EXECUTABLE=..."
#endif
#if !defined(FLEXFMU_PORTABLE) && (!defined(FLEXFMU_PYTHON_HOME) || !defined(FLEXFMU_PYTHON_EXECUTABLE))
#error "a normal build needs -DFLEXFMU_PYTHON_HOME=\"/prefix\" -DFLEXFMU_PYTHON_EXECUTABLE=\"/prefix/bin/python3.X\""
#endif
/* PyStatus_Exception() is a libpython function: read the status's own field instead. */
#define STATUS_FAILED(s) ((s)._type != 0)

static void *real_lib = NULL;
static char load_error[8192] = "";
static pthread_once_t load_once = PTHREAD_ONCE_INIT;
static char own_dir[4096] = ""; /* binaries/linux64/ of this FMU, with the trailing slash */

/* The interpreter this FMU starts when the host has none:
 *   normal:   libpython, home and executable of the installation the FMU was built with;
 *   portable: binaries/linux64/FLEXFMU_LIBPYTHON, home resources/python of the unzipped FMU, and
 *             sys.path set to its zipped standard library, lib-dynload and site-packages only. */
typedef struct {
    char libpython[4200], home[4096], executable[4200];
} Interpreter;

static int where_is_python(Interpreter *it) {
#ifdef FLEXFMU_PORTABLE
    char resources[4200];
    snprintf(it->libpython, sizeof it->libpython, "%s%s", own_dir, FLEXFMU_LIBPYTHON);
    snprintf(resources, sizeof resources, "%s../../resources/python", own_dir);
    if (realpath(resources, it->home) == NULL) {
        snprintf(load_error, sizeof load_error, "flexfmu shim: this portable FMU has no bundled Python at %s",
                 resources);
        return 0;
    }
    snprintf(it->executable, sizeof it->executable, "%s/bin/python%s", it->home, FLEXFMU_PYTHON_VERSION);
    it->executable[strlen(it->executable) - 1] = '\0'; /* "3.11." -> "python3.11" */
#else
    snprintf(it->libpython, sizeof it->libpython, "%s", FLEXFMU_LIBPYTHON);
    snprintf(it->home, sizeof it->home, "%s", FLEXFMU_PYTHON_HOME);
    snprintf(it->executable, sizeof it->executable, "%s", FLEXFMU_PYTHON_EXECUTABLE);
#endif
    return 1;
}

/* Start the interpreter isolated from the host's environment (PyConfig_InitIsolatedConfig: no
 * PYTHON* variable, no user site directory, no signal handlers, no current directory on sys.path),
 * with its home and executable given. */
static int start_pinned_interpreter(void *py, const Interpreter *it) {
    void (*init_isolated)(PyConfig *) = (void (*)(PyConfig *))dlsym(py, "PyConfig_InitIsolatedConfig");
    PyStatus (*set_bytes)(PyConfig *, wchar_t **, const char *) =
        (PyStatus (*)(PyConfig *, wchar_t **, const char *))dlsym(py, "PyConfig_SetBytesString");
    PyStatus (*initialize)(const PyConfig *) = (PyStatus (*)(const PyConfig *))dlsym(py, "Py_InitializeFromConfig");
    void (*clear)(PyConfig *) = (void (*)(PyConfig *))dlsym(py, "PyConfig_Clear");
    PyStatus (*append)(PyWideStringList *, const wchar_t *) =
        (PyStatus (*)(PyWideStringList *, const wchar_t *))dlsym(py, "PyWideStringList_Append");
    wchar_t *(*decode)(const char *, size_t *) = (wchar_t * (*)(const char *, size_t *))dlsym(py, "Py_DecodeLocale");
    void (*free_raw)(void *) = (void (*)(void *))dlsym(py, "PyMem_RawFree");
    if (!init_isolated || !set_bytes || !initialize || !clear || !append || !decode || !free_raw) {
        snprintf(load_error, sizeof load_error, "flexfmu shim: %s lacks the PyConfig embedding API", it->libpython);
        return 0;
    }
    PyConfig config;
    init_isolated(&config);
    PyStatus status = set_bytes(&config, &config.home, it->home);
    if (!STATUS_FAILED(status)) status = set_bytes(&config, &config.program_name, it->executable);
    if (!STATUS_FAILED(status)) status = set_bytes(&config, &config.executable, it->executable);
#ifdef FLEXFMU_PORTABLE
    static const char *const search[] = {"/lib/python" FLEXFMU_PYTHON_ZIP, "/lib/python" FLEXFMU_PYTHON_DIR "/lib-dynload",
                                         "/site-packages"};
    config.site_import = 0;
    config.module_search_paths_set = 1;
    for (size_t i = 0; i < sizeof search / sizeof search[0] && !STATUS_FAILED(status); i++) {
        char entry[4200];
        snprintf(entry, sizeof entry, "%s%s", it->home, search[i]);
        wchar_t *wide = decode(entry, NULL);
        if (wide == NULL) {
            snprintf(load_error, sizeof load_error, "flexfmu shim: cannot decode the path %s", entry);
            clear(&config);
            return 0;
        }
        status = append(&config.module_search_paths, wide);
        free_raw(wide);
    }
#endif
    if (!STATUS_FAILED(status)) status = initialize(&config);
    clear(&config);
    if (STATUS_FAILED(status)) {
        snprintf(load_error, sizeof load_error, "flexfmu shim: cannot start the Python at %s: %s%s%s", it->home,
                 status.func ? status.func : "", status.func ? ": " : "", status.err_msg ? status.err_msg : "unknown error");
        return 0;
    }
    return 1;
}

/* A host that already runs a Python lends it to the FMU: it must be the version the FMU's code
 * and extension modules were built for. */
static int host_python_fits(void) {
    const char *(*version)(void) = (const char *(*)(void))dlsym(RTLD_DEFAULT, "Py_GetVersion");
    if (version == NULL || strncmp(version(), FLEXFMU_PYTHON_VERSION, strlen(FLEXFMU_PYTHON_VERSION)) == 0) return 1;
    snprintf(load_error, sizeof load_error,
             "flexfmu shim: the host process runs Python %.20s; this FMU was built for Python %sx: run it in a "
             "host without Python or with that version", version(), FLEXFMU_PYTHON_VERSION);
    return 0;
}

static void load_real(void) {
    Dl_info info;
    if (!dladdr((void *)&load_real, &info) || info.dli_fname == NULL) {
        snprintf(load_error, sizeof load_error, "flexfmu shim: cannot locate its own file");
        return;
    }
    snprintf(own_dir, sizeof own_dir, "%s", info.dli_fname);
    char *slash = strrchr(own_dir, '/');
    if (slash) slash[1] = '\0'; else own_dir[0] = '\0';
    if (dlsym(RTLD_DEFAULT, "Py_IsInitialized") == NULL) {
        Interpreter it;
        if (!where_is_python(&it)) return;
        void *py = dlopen(it.libpython, RTLD_NOW | RTLD_GLOBAL);
        if (py == NULL) {
            snprintf(load_error, sizeof load_error, "flexfmu shim: cannot load %s: %s", it.libpython, dlerror());
            return;
        }
        /* Start the interpreter here, on the loading thread, and release its lock so that any thread
         * may call in. pythonfmu then leaves it alone and does not finalize it at exit: pythonfmu
         * 0.7.0 finalizes on its own worker thread, which corrupts the heap once numpy.random has
         * been used. The interpreter lives until the host process ends. */
        int (*is_initialized)(void) = (int (*)(void))dlsym(py, "Py_IsInitialized");
        void *(*save_thread)(void) = (void *(*)(void))dlsym(py, "PyEval_SaveThread");
        if (!is_initialized || !save_thread) {
            snprintf(load_error, sizeof load_error, "flexfmu shim: %s lacks the embedding API", it.libpython);
            return;
        }
        if (!is_initialized()) {
            if (!start_pinned_interpreter(py, &it)) return;
            save_thread();
        }
    } else if (!host_python_fits()) {
        return;
    }
    char path[4200];
    snprintf(path, sizeof path, "%slibpythonfmu-export.so", own_dir);
    real_lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (real_lib == NULL)
        snprintf(load_error, sizeof load_error, "flexfmu shim: cannot load %s: %s", path, dlerror());
}

/* pythonfmu takes the interpreter's lock with PyGILState_Ensure/Release around every call. On a
 * host thread that has no Python thread state, that creates and destroys one each time (an
 * mmap/munmap pair and more per FMI call). The first call from such a thread makes one and keeps
 * it, the lock released, so that pythonfmu's Ensure/Release pairs reuse it. Threads that Python
 * knows already (a Python host's) are left alone. */
static __thread int thread_checked = 0;

/* A kept thread state is never deleted, and that must not keep a Python host from exiting. When a
 * host's main thread has not imported `threading` (a script that only drives a C++ master such as
 * libcosim), the FMU's code imports it on the host's worker thread, and `threading` takes that
 * thread for the main thread: it waits at exit (threading._shutdown) until that thread's state is
 * deleted, which a kept state never is, and the process hangs. So `threading` is imported here,
 * on the new thread state, and a main thread it finds to be this foreign thread is not waited for:
 * like every thread a C library starts, which is what CPython intends for this case (bpo-1596321). */
static const char *NOT_WAITED_FOR =
    "import threading as t\n"
    "locks = getattr(t, '_shutdown_locks', None)\n"
    "if t._main_thread.ident == t.get_ident() and locks is not None:\n"
    "    with t._shutdown_locks_lock:\n"
    "        locks.discard(t._main_thread._tstate_lock)\n";

static void not_waited_for(void) {
    void *(*dict_new)(void) = (void *(*)(void))dlsym(RTLD_DEFAULT, "PyDict_New");
    void *(*run)(const char *, int, void *, void *, void *) =
        (void *(*)(const char *, int, void *, void *, void *))dlsym(RTLD_DEFAULT, "PyRun_StringFlags");
    void (*decref)(void *) = (void (*)(void *))dlsym(RTLD_DEFAULT, "Py_DecRef");
    void (*clear)(void) = (void (*)(void))dlsym(RTLD_DEFAULT, "PyErr_Clear");
    if (!dict_new || !run || !decref || !clear) return;
    void *globals = dict_new();
    if (globals == NULL) { clear(); return; }
    void *done = run(NOT_WAITED_FOR, 257 /* Py_file_input */, globals, globals, NULL);
    if (done == NULL) clear(); else decref(done);
    decref(globals);
}

static void keep_thread_state(void) {
    void *(*this_thread)(void) = (void *(*)(void))dlsym(RTLD_DEFAULT, "PyGILState_GetThisThreadState");
    int (*ensure)(void) = (int (*)(void))dlsym(RTLD_DEFAULT, "PyGILState_Ensure");
    void *(*save_thread)(void) = (void *(*)(void))dlsym(RTLD_DEFAULT, "PyEval_SaveThread");
    if (this_thread && ensure && save_thread && this_thread() == NULL) {
        ensure();
        not_waited_for();
        save_thread();
    }
}

static void *real(const char *name) {
    pthread_once(&load_once, load_real);
    if (real_lib == NULL) return NULL;
    if (!thread_checked) {
        thread_checked = 1;
        keep_thread_state();
    }
    return dlsym(real_lib, name);
}

/* ---- logging: one wrapper per instance ---------------------------------------------------- */
typedef struct Wrapper {
    fmi2CallbackFunctions callbacks; /* the importer's */
    fmi2CallbackFunctions ours;      /* handed to pythonfmu */
    int logging_on;
    int error_logged; /* the model reported an error during the current call */
    fmi2Component component;
    struct Wrapper *next;
} Wrapper;

static Wrapper *wrappers = NULL;
static int errors_logged = 0; /* some instance has error_logged set: the fast path checks only this */
static pthread_mutex_t wrappers_lock = PTHREAD_MUTEX_INITIALIZER;

static void shim_logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                        fmi2String category, fmi2String message, ...) {
    Wrapper *w = (Wrapper *)env;
    if (w == NULL) return;
    if (status == fmi2Error) { /* see status_of */
        w->error_logged = 1;
        __atomic_store_n(&errors_logged, 1, __ATOMIC_RELAXED);
    }
    if (w->callbacks.logger == NULL) return;
    if (status < fmi2Warning && !w->logging_on) return;
    if (category == NULL || category[0] == '\0') {
        static const char *names[] = {"logAll", "logStatusWarning", "logStatusDiscard", "logStatusError",
                                      "logStatusFatal", "logAll"};
        category = (status >= 0 && status <= 5) ? names[status] : "logAll";
    }
    /* The importer's logger takes a printf format. Pass the message as a format with no arguments
     * and every '%' doubled: printf-style loggers print it as it is, and loggers that cannot read
     * variadic arguments (ctypes-based ones such as fmpy's) still get the whole text. */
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
    w->callbacks.logger(w->callbacks.componentEnvironment, instance, status, category, escaped);
    free(escaped);
}

static Wrapper *find_wrapper(fmi2Component c) {
    pthread_mutex_lock(&wrappers_lock);
    Wrapper *w = wrappers;
    while (w && w->component != c) w = w->next;
    pthread_mutex_unlock(&wrappers_lock);
    return w;
}

#define REAL(name) ((name##TYPE *)real(#name))

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String guid,
                              fmi2String resourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    fmi2InstantiateTYPE *f = REAL(fmi2Instantiate);
    if (f == NULL) {
        if (functions && functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Fatal, "logStatusFatal", "%s",
                              load_error[0] ? load_error : "flexfmu shim: fmi2Instantiate not found");
        return NULL;
    }
    Wrapper *w = calloc(1, sizeof *w);
    if (w == NULL) return NULL;
    if (functions) w->callbacks = *functions;
    w->ours = w->callbacks;
    w->ours.logger = shim_logger;
    w->ours.componentEnvironment = w;
    w->logging_on = loggingOn;
    fmi2Component c = f(instanceName, fmuType, guid, resourceLocation, &w->ours, visible, fmi2True);
    if (c == NULL) {
        free(w);
        return NULL;
    }
    w->component = c;
    pthread_mutex_lock(&wrappers_lock);
    w->next = wrappers;
    wrappers = w;
    pthread_mutex_unlock(&wrappers_lock);
    return c;
}

void fmi2FreeInstance(fmi2Component c) {
    fmi2FreeInstanceTYPE *f = REAL(fmi2FreeInstance);
    if (f) f(c);
    pthread_mutex_lock(&wrappers_lock);
    for (Wrapper **p = &wrappers; *p; p = &(*p)->next) {
        if ((*p)->component == c) {
            Wrapper *dead = *p;
            *p = dead->next;
            free(dead);
            break;
        }
    }
    pthread_mutex_unlock(&wrappers_lock);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    Wrapper *w = find_wrapper(c);
    if (w) w->logging_on = loggingOn;
    fmi2SetDebugLoggingTYPE *f = REAL(fmi2SetDebugLogging);
    if (f == NULL) return fmi2Error;
    return loggingOn ? f(c, fmi2True, nCategories, categories) : f(c, fmi2True, 0, NULL);
}

/* ---- plain forwarding ----------------------------------------------------------------------- */
const char *fmi2GetTypesPlatform(void) {
    fmi2GetTypesPlatformTYPE *f = REAL(fmi2GetTypesPlatform);
    return f ? f() : fmi2TypesPlatform;
}

const char *fmi2GetVersion(void) {
    fmi2GetVersionTYPE *f = REAL(fmi2GetVersion);
    return f ? f() : fmi2Version;
}

/* A call during which the model reported an error returns at least Error. pythonfmu has no other
 * way: an exception that reaches it is returned as Fatal, and it has then released the instance's
 * Python objects (freeing the instance would release them twice). flexfmu's slave therefore
 * catches every exception of the model's code, logs it with status Error and returns; the
 * instance stays whole, and the importer may free it, or restore a saved state. */
static fmi2Status status_of(fmi2Component c, fmi2Status status) {
    if (!__atomic_load_n(&errors_logged, __ATOMIC_RELAXED)) return status;
    Wrapper *w = find_wrapper(c);
    if (w == NULL || !w->error_logged) return status;
    w->error_logged = 0;
    pthread_mutex_lock(&wrappers_lock);
    int others = 0;
    for (Wrapper *v = wrappers; v; v = v->next) others |= v->error_logged;
    if (!others) __atomic_store_n(&errors_logged, 0, __ATOMIC_RELAXED);
    pthread_mutex_unlock(&wrappers_lock);
    return status < fmi2Error ? fmi2Error : status;
}

#define FORWARD(name, params, args)                    \
    fmi2Status name params {                           \
        name##TYPE *f = REAL(name);                    \
        return f ? status_of(c, f args) : fmi2Fatal;   \
    }

FORWARD(fmi2SetupExperiment, (fmi2Component c, fmi2Boolean tolDef, fmi2Real tol, fmi2Real start,
                              fmi2Boolean stopDef, fmi2Real stop), (c, tolDef, tol, start, stopDef, stop))
FORWARD(fmi2EnterInitializationMode, (fmi2Component c), (c))
FORWARD(fmi2ExitInitializationMode, (fmi2Component c), (c))
FORWARD(fmi2Terminate, (fmi2Component c), (c))
FORWARD(fmi2Reset, (fmi2Component c), (c))
FORWARD(fmi2GetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]), (c, vr, n, v))
FORWARD(fmi2GetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]), (c, vr, n, v))
FORWARD(fmi2GetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]), (c, vr, n, v))
FORWARD(fmi2GetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]), (c, vr, n, v))
FORWARD(fmi2SetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]), (c, vr, n, v))
FORWARD(fmi2SetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]),
        (c, vr, n, v))
FORWARD(fmi2SetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]),
        (c, vr, n, v))
FORWARD(fmi2SetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]),
        (c, vr, n, v))
FORWARD(fmi2GetFMUstate, (fmi2Component c, fmi2FMUstate *s), (c, s))
FORWARD(fmi2SetFMUstate, (fmi2Component c, fmi2FMUstate s), (c, s))
FORWARD(fmi2FreeFMUstate, (fmi2Component c, fmi2FMUstate *s), (c, s))
FORWARD(fmi2SerializedFMUstateSize, (fmi2Component c, fmi2FMUstate s, size_t *size), (c, s, size))
FORWARD(fmi2SerializeFMUstate, (fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t size), (c, s, b, size))
FORWARD(fmi2DeSerializeFMUstate, (fmi2Component c, const fmi2Byte b[], size_t size, fmi2FMUstate *s),
        (c, b, size, s))
FORWARD(fmi2GetDirectionalDerivative, (fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                       const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[]),
        (c, u, nu, z, nz, dv, dz))
FORWARD(fmi2SetRealInputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                      const fmi2Integer order[], const fmi2Real v[]), (c, vr, n, order, v))
FORWARD(fmi2GetRealOutputDerivatives, (fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], fmi2Real v[]), (c, vr, n, order, v))
FORWARD(fmi2DoStep, (fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noPrior), (c, t, h, noPrior))
FORWARD(fmi2CancelStep, (fmi2Component c), (c))
FORWARD(fmi2GetStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Status *v), (c, k, v))
FORWARD(fmi2GetRealStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Real *v), (c, k, v))
FORWARD(fmi2GetIntegerStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Integer *v), (c, k, v))
FORWARD(fmi2GetBooleanStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v), (c, k, v))
FORWARD(fmi2GetStringStatus, (fmi2Component c, const fmi2StatusKind k, fmi2String *v), (c, k, v))
