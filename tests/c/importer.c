/* A minimal FMI 2.0 co-simulation importer that links nothing of Python (tests/test_c_host.py).
   usage: importer FMU_DIR MODEL_IDENTIFIER GUID STEP N_STEPS VR_OUT[,VR_OUT...] [SETTING ...]
   A SETTING is VR=REAL, or sVR=TEXT for a String; settings are made in initialization mode, except
   @state=K: after step K the state is taken (fmi2GetFMUstate), serialized into a byte array and the
   state freed; after the last step it is deserialized, set, and steps K+1.. are run and printed again.
   @thread=1 (anywhere among the settings) makes every FMI call from a second thread, not the main one.
   Prints "time,output..." after initialization and after every step; log messages go to stderr. */
#include <dlfcn.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    va_list args; va_start(args, message);
    fprintf(stderr, "[%s][%d][%s] ", name, (int)status, category);
    vfprintf(stderr, message, args); fputc('\n', stderr); va_end(args);
}

#define LOAD(T, name) T name = (T)dlsym(lib, #name); if (!name) { fprintf(stderr, "missing %s\n", #name); return 3; }

static int run(int argc, char **argv) {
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
    for (char *tok = strtok(argv[6], ","); tok && nout < 64; tok = strtok(NULL, ",")) out[nout++] = (fmi2ValueReference)atoi(tok);
    if (fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) > fmi2Warning) return 5;
    if (fmi2EnterInitializationMode(c) > fmi2Warning) return 5;
    int state_at = -1;
    for (int i = 7; i < argc; i++) {
        char *eq = strchr(argv[i], '='); if (!eq) return 2;
        if (strncmp(argv[i], "@state=", 7) == 0) { state_at = atoi(eq + 1); continue; }
        if (strncmp(argv[i], "@thread=", 8) == 0) continue;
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
    fmi2Real y[64];
    fmi2Byte *saved = NULL; size_t saved_size = 0;
    for (int k = 0; k <= n; k++) {
        if (fmi2GetReal(c, out, nout, y) > fmi2Warning) return 6;
        printf("%.17g", k * h);
        for (int j = 0; j < nout; j++) printf(",%.17g", y[j]);
        printf("\n");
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
            printf("%.17g", (k + 1) * h);
            for (int j = 0; j < nout; j++) printf(",%.17g", y[j]);
            printf("\n");
        }
    }
    fmi2Terminate(c); fmi2FreeInstance(c);
    return 0;
}

typedef struct { int argc; char **argv; int status; } Job;

static void *run_job(void *p) {
    Job *job = p;
    job->status = run(job->argc, job->argv);
    return NULL;
}

int main(int argc, char **argv) {
    if (argc < 7) { fprintf(stderr, "usage\n"); return 2; }
    int threaded = 0;
    for (int i = 7; i < argc; i++) threaded |= strcmp(argv[i], "@thread=1") == 0;
    if (!threaded) return run(argc, argv);
    Job job = {argc, argv, 0};
    pthread_t worker;
    if (pthread_create(&worker, NULL, run_job, &job) != 0) return 10;
    pthread_join(worker, NULL);
    return job.status;
}
