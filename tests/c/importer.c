/* A minimal FMI 2.0 co-simulation importer that links nothing of Python (tests/test_c_host.py).
   usage: importer FMU_DIR MODEL_IDENTIFIER GUID STEP N_STEPS VR_OUT[,VR_OUT...] [SETTING ...]
   A SETTING is VR=REAL, or sVR=TEXT for a String; settings are made in initialization mode, except
   @state=K: after step K the state is taken (fmi2GetFMUstate), serialized into a byte array and the
   state freed; after the last step it is deserialized, set, and steps K+1.. are run and printed again.
   @thread=1 (anywhere among the settings) makes every FMI call from a second thread, not the main one.
   @pair=1 runs two instances of the FMU at once, each on a thread of its own, and prints the first's
   rows after a line "# instance 0", then the second's after "# instance 1".
   @load=FILE: after initialization, the bytes of FILE are deserialized (fmi2DeSerializeFMUstate) and
   set (fmi2SetFMUstate); a refusal exits 9.
   Prints "time,output..." after initialization and after every step; log messages go to stderr. */
#include <dlfcn.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"
#include "read_file.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    va_list args; va_start(args, message);
    fprintf(stderr, "[%s][%d][%s] ", name, (int)status, category);
    vfprintf(stderr, message, args); fputc('\n', stderr); va_end(args);
}

#define LOAD(T, name) T name = (T)dlsym(lib, #name); if (!name) { fprintf(stderr, "missing %s\n", #name); return 3; }

static int run(int argc, char **argv, FILE *out_file) {
    char path[4096];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", argv[1], argv[2]);
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen failed: %s\n", dlerror()); return 3; }
    LOAD(fmi2InstantiateTYPE *, fmi2Instantiate)
    LOAD(fmi2SetupExperimentTYPE *, fmi2SetupExperiment)
    LOAD(fmi2EnterInitializationModeTYPE *, fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationModeTYPE *, fmi2ExitInitializationMode)
    LOAD(fmi2DoStepTYPE *, fmi2DoStep)
    LOAD(fmi2GetRealTYPE *, fmi2GetReal)
    LOAD(fmi2SetRealTYPE *, fmi2SetReal)
    LOAD(fmi2SetStringTYPE *, fmi2SetString)
    LOAD(fmi2TerminateTYPE *, fmi2Terminate)
    LOAD(fmi2GetFMUstateTYPE *, fmi2GetFMUstate)
    LOAD(fmi2SetFMUstateTYPE *, fmi2SetFMUstate)
    LOAD(fmi2FreeFMUstateTYPE *, fmi2FreeFMUstate)
    LOAD(fmi2SerializedFMUstateSizeTYPE *, fmi2SerializedFMUstateSize)
    LOAD(fmi2SerializeFMUstateTYPE *, fmi2SerializeFMUstate)
    LOAD(fmi2DeSerializeFMUstateTYPE *, fmi2DeSerializeFMUstate)
    LOAD(fmi2FreeInstanceTYPE *, fmi2FreeInstance)
    char uri[4200];
    snprintf(uri, sizeof uri, "file://%s/resources", argv[1]);
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = fmi2Instantiate("c_importer", fmi2CoSimulation, argv[3], uri, &cb, fmi2False, fmi2True);
    if (!c) { fprintf(stderr, "instantiate failed\n"); return 4; }
    double h = atof(argv[4]); int n = atoi(argv[5]);
    fmi2ValueReference out[64]; int nout = 0;
    char *rest = NULL;
    for (char *tok = strtok_r(argv[6], ",", &rest); tok && nout < 64; tok = strtok_r(NULL, ",", &rest)) out[nout++] = (fmi2ValueReference)atoi(tok);
    if (fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) > fmi2Warning) return 5;
    if (fmi2EnterInitializationMode(c) > fmi2Warning) return 5;
    int state_at = -1;
    const char *load_from = NULL;
    for (int i = 7; i < argc; i++) {
        char *eq = strchr(argv[i], '='); if (!eq) return 2;
        if (strncmp(argv[i], "@state=", 7) == 0) { state_at = atoi(eq + 1); continue; }
        if (strncmp(argv[i], "@load=", 6) == 0) { load_from = eq + 1; continue; }
        if (strncmp(argv[i], "@thread=", 8) == 0 || strncmp(argv[i], "@pair=", 6) == 0) continue;
        if (argv[i][0] == 's') {
            fmi2ValueReference vr = (fmi2ValueReference)atoi(argv[i] + 1);
            fmi2String text = eq + 1;
            if (fmi2SetString(c, &vr, 1, &text) > fmi2Warning) return 5;
        } else {
            fmi2ValueReference vr = (fmi2ValueReference)atoi(argv[i]);
            fmi2Real v = atof(eq + 1);
            if (fmi2SetReal(c, &vr, 1, &v) > fmi2Warning) return 5;
        }
    }
    if (fmi2ExitInitializationMode(c) > fmi2Warning) return 5;
    if (load_from) {
        size_t size = 0; char *bytes = read_file(load_from, &size); fmi2FMUstate s = NULL;
        if (!bytes) { fprintf(stderr, "cannot read %s\n", load_from); return 2; }
        int refused = fmi2DeSerializeFMUstate(c, (const fmi2Byte *)bytes, size, &s) > fmi2Warning
                      || fmi2SetFMUstate(c, s) > fmi2Warning;
        free(bytes);
        if (s) fmi2FreeFMUstate(c, &s);
        if (refused) { fmi2FreeInstance(c); return 9; }
    }
    fmi2Real y[64];
    fmi2Byte *saved = NULL; size_t saved_size = 0;
    for (int k = 0; k <= n; k++) {
        if (fmi2GetReal(c, out, nout, y) > fmi2Warning) return 6;
        fprintf(out_file, "%.17g", k * h);
        for (int j = 0; j < nout; j++) fprintf(out_file, ",%.17g", y[j]);
        fprintf(out_file, "\n");
        if (k == state_at) {
            fmi2FMUstate s = NULL;
            if (fmi2GetFMUstate(c, &s) > fmi2Warning || fmi2SerializedFMUstateSize(c, s, &saved_size) > fmi2Warning) return 8;
            saved = malloc(saved_size);
            if (fmi2SerializeFMUstate(c, s, saved, saved_size) > fmi2Warning) return 8;
            fmi2FreeFMUstate(c, &s);
        }
        if (k < n && fmi2DoStep(c, k * h, h, fmi2True) > fmi2Warning) return 7;
    }
    if (saved) {
        fmi2FMUstate s = NULL;
        if (fmi2DeSerializeFMUstate(c, saved, saved_size, &s) > fmi2Warning || fmi2SetFMUstate(c, s) > fmi2Warning) return 9;
        fmi2FreeFMUstate(c, &s); free(saved);
        for (int k = state_at; k < n; k++) {
            if (fmi2DoStep(c, k * h, h, fmi2True) > fmi2Warning) return 7;
            if (fmi2GetReal(c, out, nout, y) > fmi2Warning) return 6;
            fprintf(out_file, "%.17g", (k + 1) * h);
            for (int j = 0; j < nout; j++) fprintf(out_file, ",%.17g", y[j]);
            fprintf(out_file, "\n");
        }
    }
    fmi2Terminate(c); fmi2FreeInstance(c);
    return 0;
}

typedef struct { int argc; char **argv; int status; FILE *out; } Job;

static void *run_job(void *p) {
    Job *job = p;
    job->status = run(job->argc, job->argv, job->out);
    return NULL;
}

static int has(int argc, char **argv, const char *setting) {
    for (int i = 7; i < argc; i++) if (strcmp(argv[i], setting) == 0) return 1;
    return 0;
}

int main(int argc, char **argv) {
    if (argc < 7) { fprintf(stderr, "usage: importer FMU_DIR ID GUID STEP N VRS [SETTING...]\n"); return 2; }
    if (has(argc, argv, "@pair=1")) {  /* two instances at once, one thread each */
        char *copy[2][64];
        Job jobs[2];
        pthread_t threads[2];
        for (int t = 0; t < 2; t++) {  /* run() tokenizes its VR list in place: each its own copy */
            for (int i = 0; i < argc && i < 64; i++) copy[t][i] = strdup(argv[i]);
            jobs[t] = (Job){argc, copy[t], 0, tmpfile()};
            if (!jobs[t].out || pthread_create(&threads[t], NULL, run_job, &jobs[t]) != 0) return 10;
        }
        for (int t = 0; t < 2; t++) {
            pthread_join(threads[t], NULL);
            if (jobs[t].status) return jobs[t].status;
            printf("# instance %d\n", t);
            rewind(jobs[t].out);
            int ch;
            while ((ch = fgetc(jobs[t].out)) != EOF) putchar(ch);
        }
        return 0;
    }
    if (!has(argc, argv, "@thread=1")) return run(argc, argv, stdout);
    Job job = {argc, argv, 0, stdout};
    pthread_t worker;
    if (pthread_create(&worker, NULL, run_job, &job) != 0) return 10;
    pthread_join(worker, NULL);
    return job.status;
}
