/* A minimal FMI 3.0 co-simulation importer that links nothing of Python (tests/test_fmi3.py).
   usage: importer3 FMU_DIR MODEL_IDENTIFIER TOKEN STEP N_STEPS VR_OUT[,VR_OUT...] [SETTING ...]
   A SETTING is VR=FLOAT64, or sVR=TEXT for a String; settings are made in initialization mode,
   except @state=K: after step K the state is taken (fmi3GetFMUState), serialized into a byte array
   and the state freed; after the last step it is deserialized, set, and steps K+1.. are run and
   printed again. @thread=1 makes every FMI call from a second thread, not the main one.
   @load=FILE: after initialization, the bytes of FILE are deserialized (fmi3DeserializeFMUState)
   and set (fmi3SetFMUState); a refusal exits 9.
   @clock=VR:EVERY instantiates with event mode and ticks the input clock VR at the start of every
   EVERY-th step (Event Mode, fmi3SetClock, fmi3UpdateDiscreteStates, fmi3EnterStepMode); the
   outputs are printed after the tick; EVERY -1: event mode, and the clock never ticked.
   Checks of FMI 3.0's rules, each failing the run with a line "RULE ..." on stderr:
   @categories=NAME,NAME,... (the FMU's LogCategories, empty for none): every message's category is
   one of them, or NULL where there are none (exit 20); and, where logStatusError is one, an error
   provoked after fmi3SetDebugLogging(off, logStatusError) is not logged, and after (on, all) is
   (exit 20), all categories staying on. @frozen=VR,VR,... (clocked Float64 outputs): none changes inside fmi3DoStep (exit 21).
   Prints "time,output..." after initialization and after every step; log messages go to stderr. */
#include <dlfcn.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi3Functions.h"
#include "read_file.h"

static char categories[4096]; /* ",a,b," of @categories=a,b */
static int check_categories = 0, wrong_categories = 0, messages = 0;

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    fprintf(stderr, "[%s][%d][%s] %s\n", (const char *)env, (int)status, category ? category : "NULL", message);
    messages++;
    if (!check_categories) return;
    char wanted[512];
    snprintf(wanted, sizeof wanted, ",%s,", category ? category : "");
    int declared_none = strcmp(categories, ",,") == 0;
    if (declared_none ? category != NULL : (category == NULL || strstr(categories, wanted) == NULL)) {
        fprintf(stderr, "RULE log category: %s is %s\n", category ? category : "NULL",
                declared_none ? "given, but the FMU declares no LogCategories (FMI 3.0: then NULL)"
                              : "not one of the FMU's LogCategories");
        wrong_categories++;
    }
}

/* Which of the @frozen outputs differ between two readings: the first's index, or -1. */
static int changed(const fmi3Float64 *before, const fmi3Float64 *after, size_t n) {
    for (size_t j = 0; j < n; j++)
        if (before[j] != after[j]) return (int)j;
    return -1;
}

#define LOAD(name) name##TYPE *name = (name##TYPE *)dlsym(lib, #name); if (!name) { fprintf(stderr, "missing %s\n", #name); return 3; }

static int run(int argc, char **argv) {
    char path[4096];
    snprintf(path, sizeof path, "%s/binaries/x86_64-linux/%s.so", argv[1], argv[2]);
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen failed: %s\n", dlerror()); return 3; }
    LOAD(fmi3InstantiateCoSimulation)
    LOAD(fmi3EnterInitializationMode)
    LOAD(fmi3ExitInitializationMode)
    LOAD(fmi3DoStep)
    LOAD(fmi3GetFloat64)
    LOAD(fmi3SetFloat64)
    LOAD(fmi3SetString)
    LOAD(fmi3Terminate)
    LOAD(fmi3GetFMUState)
    LOAD(fmi3SetFMUState)
    LOAD(fmi3FreeFMUState)
    LOAD(fmi3SerializedFMUStateSize)
    LOAD(fmi3SerializeFMUState)
    LOAD(fmi3DeserializeFMUState)
    LOAD(fmi3FreeInstance)
    LOAD(fmi3EnterEventMode)
    LOAD(fmi3EnterStepMode)
    LOAD(fmi3SetClock)
    LOAD(fmi3UpdateDiscreteStates)
    LOAD(fmi3SetDebugLogging)
    LOAD(fmi3GetFloat32)
    fmi3ValueReference clock = 0; int every = 0;
    fmi3ValueReference frozen[64]; size_t nfrozen = 0;
    for (int i = 7; i < argc; i++) {
        if (strncmp(argv[i], "@clock=", 7) == 0 && sscanf(argv[i] + 7, "%u:%d", &clock, &every) != 2) return 2;
        if (strncmp(argv[i], "@categories=", 12) == 0) {
            check_categories = 1;
            snprintf(categories, sizeof categories, ",%s,", argv[i] + 12);
        }
        if (strncmp(argv[i], "@frozen=", 8) == 0) {
            char list[4096], *rest_f = NULL;
            snprintf(list, sizeof list, "%s", argv[i] + 8);
            for (char *tok = strtok_r(list, ",", &rest_f); tok && nfrozen < 64; tok = strtok_r(NULL, ",", &rest_f))
                frozen[nfrozen++] = (fmi3ValueReference)atoi(tok);
        }
    }
    char resources[4200];
    snprintf(resources, sizeof resources, "%s/resources/", argv[1]);
    fmi3Instance c = fmi3InstantiateCoSimulation("c_importer", argv[3], resources, fmi3False, fmi3False,
                                                 every != 0, fmi3False, NULL, 0, "c_importer", logger, NULL);
    if (!c) { fprintf(stderr, "instantiate failed\n"); return 4; }
    if (check_categories) { /* an error on purpose: a Float32 this FMU does not have */
        fmi3ValueReference none = 0; fmi3Float32 ignored;
        int before = messages;
        fmi3GetFloat32(c, &none, 1, &ignored, 1);
        if (messages == before) { fprintf(stderr, "RULE log category: the provoked error was not logged\n"); return 20; }
        if (strstr(categories, ",logStatusError,")) {
            fmi3String off[] = {"logStatusError"};
            before = messages;
            if (fmi3SetDebugLogging(c, fmi3False, 1, off) > fmi3Warning) return 20;
            fmi3GetFloat32(c, &none, 1, &ignored, 1);
            if (messages != before) { fprintf(stderr, "RULE log category: logStatusError was switched off, and logged\n"); return 20; }
            if (fmi3SetDebugLogging(c, fmi3True, 0, NULL) > fmi3Warning) return 20;
            fmi3GetFloat32(c, &none, 1, &ignored, 1);
            if (messages == before) { fprintf(stderr, "RULE log category: logStatusError was switched on, and not logged\n"); return 20; }
        } /* every category on from here: what the run logs is checked too */
    }
    double h = atof(argv[4]); int n = atoi(argv[5]);
    fmi3ValueReference out[64]; size_t nout = 0;
    char *rest = NULL;
    for (char *tok = strtok_r(argv[6], ",", &rest); tok && nout < 64; tok = strtok_r(NULL, ",", &rest)) out[nout++] = (fmi3ValueReference)atoi(tok);
    if (fmi3EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3False, 0.0) > fmi3Warning) return 5;
    int state_at = -1;
    const char *load_from = NULL;
    for (int i = 7; i < argc; i++) {
        char *eq = strchr(argv[i], '='); if (!eq) return 2;
        if (strncmp(argv[i], "@state=", 7) == 0) { state_at = atoi(eq + 1); continue; }
        if (strncmp(argv[i], "@load=", 6) == 0) { load_from = eq + 1; continue; }
        if (argv[i][0] == '@') continue; /* the importer's own options, read above */
        if (argv[i][0] == 's') {
            fmi3ValueReference vr = (fmi3ValueReference)atoi(argv[i] + 1);
            fmi3String text = eq + 1;
            if (fmi3SetString(c, &vr, 1, &text, 1) > fmi3Warning) return 5;
        } else {
            fmi3ValueReference vr = (fmi3ValueReference)atoi(argv[i]);
            fmi3Float64 v = atof(eq + 1);
            if (fmi3SetFloat64(c, &vr, 1, &v, 1) > fmi3Warning) return 5;
        }
    }
    if (fmi3ExitInitializationMode(c) > fmi3Warning) return 5;
    if (load_from) { /* @load=FILE: the bytes of FILE deserialized and set; a refusal exits 9 */
        size_t size = 0; char *bytes = read_file(load_from, &size); fmi3FMUState s = NULL;
        if (!bytes) { fprintf(stderr, "cannot read %s\n", load_from); return 2; }
        int refused = fmi3DeserializeFMUState(c, (const fmi3Byte *)bytes, size, &s) > fmi3Warning
                      || fmi3SetFMUState(c, s) > fmi3Warning;
        free(bytes);
        if (s) fmi3FreeFMUState(c, &s);
        if (refused) { fmi3FreeInstance(c); return 9; }
    }
    if (every < 0 && fmi3EnterStepMode(c) > fmi3Warning) return 11; /* initialization ended in Event Mode */
    fmi3Float64 y[64], held[64], now[64];
    fmi3Byte *saved = NULL; size_t saved_size = 0;
    fmi3Boolean event, terminate, early; fmi3Float64 last;
    /* at the start of step k: the tick, where one falls (initialization ends in Event Mode) */
#define TICK(k)                                                                                         \
    if (every > 0 && (k) % every == 0 && (k) < n) {                                                     \
        fmi3Boolean need, end, nominals, values, defined; fmi3Float64 next; const fmi3Clock on = fmi3True; \
        if ((k) > 0 && fmi3EnterEventMode(c) > fmi3Warning) return 11;                                  \
        if (fmi3SetClock(c, &clock, 1, &on) > fmi3Warning) return 11;                                   \
        if (fmi3UpdateDiscreteStates(c, &need, &end, &nominals, &values, &defined, &next) > fmi3Warning) \
            return 11;                                                                                  \
        if (need || end || fmi3EnterStepMode(c) > fmi3Warning) return 11;                               \
    }
    for (int k = 0; k <= n; k++) {
        TICK(k)
        if (fmi3GetFloat64(c, out, nout, y, nout) > fmi3Warning) return 6;
        printf("%.17g", k * h);
        for (size_t j = 0; j < nout; j++) printf(",%.17g", y[j]);
        printf("\n");
        if (k == state_at) {
            fmi3FMUState s = NULL;
            if (fmi3GetFMUState(c, &s) > fmi3Warning || fmi3SerializedFMUStateSize(c, s, &saved_size) > fmi3Warning) return 8;
            saved = malloc(saved_size);
            if (fmi3SerializeFMUState(c, s, saved, saved_size) > fmi3Warning) return 8;
            fmi3FreeFMUState(c, &s);
        }
        if (nfrozen && fmi3GetFloat64(c, frozen, nfrozen, held, nfrozen) > fmi3Warning) return 6;
        if (k < n && fmi3DoStep(c, k * h, h, fmi3True, &event, &terminate, &early, &last) > fmi3Warning) return 7;
        if (nfrozen && k < n) {
            if (fmi3GetFloat64(c, frozen, nfrozen, now, nfrozen) > fmi3Warning) return 6;
            int j = changed(held, now, nfrozen);
            if (j >= 0) {
                fprintf(stderr, "RULE clocked output %u changed in fmi3DoStep from t=%.17g: %.17g -> %.17g\n", frozen[j],
                        k * h, held[j], now[j]);
                return 21;
            }
        }
    }
    if (saved) {
        fmi3FMUState s = NULL;
        if (fmi3DeserializeFMUState(c, saved, saved_size, &s) > fmi3Warning || fmi3SetFMUState(c, s) > fmi3Warning) return 9;
        fmi3FreeFMUState(c, &s); free(saved);
        for (int k = state_at; k < n; k++) { /* as the first run: step, then the next instant's tick, then read */
            if (fmi3DoStep(c, k * h, h, fmi3True, &event, &terminate, &early, &last) > fmi3Warning) return 7;
            TICK(k + 1)
            if (fmi3GetFloat64(c, out, nout, y, nout) > fmi3Warning) return 6;
            printf("%.17g", (k + 1) * h);
            for (size_t j = 0; j < nout; j++) printf(",%.17g", y[j]);
            printf("\n");
        }
    }
    fmi3Terminate(c); fmi3FreeInstance(c);
    return wrong_categories ? 20 : 0;
}

typedef struct { int argc; char **argv; int status; } Job;

static void *run_job(void *p) {
    Job *job = p;
    job->status = run(job->argc, job->argv);
    return NULL;
}

int main(int argc, char **argv) {
    if (argc < 7) { fprintf(stderr, "usage: importer3 FMU_DIR ID TOKEN STEP N VRS [SETTING...]\n"); return 2; }
    int threaded = 0;
    for (int i = 7; i < argc; i++) threaded |= strcmp(argv[i], "@thread=1") == 0;
    if (!threaded) return run(argc, argv);
    Job job = {argc, argv, 0};
    pthread_t worker;
    if (pthread_create(&worker, NULL, run_job, &job) != 0) return 10;
    pthread_join(worker, NULL);
    return job.status;
}
