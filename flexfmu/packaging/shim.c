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
#include "fmi2Functions.h"
#include "python_host.h"

static void *real_lib = NULL;
static pthread_once_t load_once = PTHREAD_ONCE_INIT;

static void load_real(void) {
    if (!python_ready()) return;
    char path[4200];
    snprintf(path, sizeof path, "%slibpythonfmu-export.so", own_dir);
    real_lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (real_lib == NULL)
        snprintf(load_error, sizeof load_error, "flexfmu shim: cannot load %s: %s", path, dlerror());
}

static void *real(const char *name) {
    pthread_once(&load_once, load_real);
    if (real_lib == NULL) return NULL;
    python_thread_state();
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
