/* flexfmu: the Python an FMU's binary runs its model in, shared by the FMI 2.0 and FMI 3.0 runtimes
 * (runtime2.c, runtime3.c) through runtime.h, which each of them includes once.
 *
 * python_ready() makes the Python C API globally visible: if the host already has it (a Python
 * process), it is used as it is (if it is the version the FMU was built for); otherwise the
 * libpython the FMU was built against (FLEXFMU_LIBPYTHON) is loaded with RTLD_GLOBAL, so that
 * extension modules such as numpy resolve against it too, and the interpreter is started, pinned to
 * the Python installation the FMU was built with (or, portable, to the one it carries), and never
 * finalized. python_thread_state() gives each host thread one kept Python thread state.
 */
#ifndef FLEXFMU_PYTHON_HOST_H
#define FLEXFMU_PYTHON_HOST_H
#ifndef _GNU_SOURCE
#define _GNU_SOURCE
#endif
#include <dlfcn.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Only for the layout of PyConfig and PyStatus: every Python function is looked up with dlsym,
 * since the FMU must load in hosts that have no libpython loaded. */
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

static char load_error[8192] = "";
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
        snprintf(load_error, sizeof load_error, "flexfmu: this portable FMU has no bundled Python at %s",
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
        snprintf(load_error, sizeof load_error, "flexfmu: %s lacks the PyConfig embedding API", it->libpython);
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
            snprintf(load_error, sizeof load_error, "flexfmu: cannot decode the path %s", entry);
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
        snprintf(load_error, sizeof load_error, "flexfmu: cannot start the Python at %s: %s%s%s", it->home,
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
             "flexfmu: the host process runs Python %.20s; this FMU was built for Python %sx: run it in a "
             "host without Python or with that version", version(), FLEXFMU_PYTHON_VERSION);
    return 0;
}

/* Find this file's directory, then start or borrow the interpreter; 0 (load_error says why) if not. */
static int python_ready(void) {
    Dl_info info;
    if (!dladdr((void *)&python_ready, &info) || info.dli_fname == NULL) {
        snprintf(load_error, sizeof load_error, "flexfmu: the FMU's binary cannot locate its own file");
        return 0;
    }
    snprintf(own_dir, sizeof own_dir, "%s", info.dli_fname);
    char *slash = strrchr(own_dir, '/');
    if (slash) slash[1] = '\0'; else own_dir[0] = '\0';
    if (dlsym(RTLD_DEFAULT, "Py_IsInitialized") != NULL) return host_python_fits();
    Interpreter it;
    if (!where_is_python(&it)) return 0;
    void *py = dlopen(it.libpython, RTLD_NOW | RTLD_GLOBAL);
    if (py == NULL) {
        snprintf(load_error, sizeof load_error, "flexfmu: cannot load %s: %s", it.libpython, dlerror());
        return 0;
    }
    /* Start the interpreter here, on the loading thread, and release its lock so that any thread
     * may call in. It is never finalized: pythonfmu 0.7.0 would finalize it on its own worker thread,
     * which corrupts the heap once numpy.random has been used. The interpreter lives until the host
     * process ends. */
    int (*is_initialized)(void) = (int (*)(void))dlsym(py, "Py_IsInitialized");
    void *(*save_thread)(void) = (void *(*)(void))dlsym(py, "PyEval_SaveThread");
    if (!is_initialized || !save_thread) {
        snprintf(load_error, sizeof load_error, "flexfmu: %s lacks the embedding API", it.libpython);
        return 0;
    }
    if (!is_initialized()) {
        if (!start_pinned_interpreter(py, &it)) return 0;
        save_thread();
    }
    return 1;
}

/* The FMU takes the interpreter's lock with PyGILState_Ensure/Release around every call. On a
 * host thread that has no Python thread state, that creates and destroys one each time (an
 * mmap/munmap pair and more per FMI call). The first call from such a thread makes one and keeps
 * it, the lock released, so that the Ensure/Release pairs reuse it. Threads that Python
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

static void python_thread_state(void) {
    if (!thread_checked) {
        thread_checked = 1;
        keep_thread_state();
    }
}
#endif
