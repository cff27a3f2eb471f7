/* A small FMI 3.0 co-simulation FMU in plain C, written from the standard (tests/test_fmi3.py): it
   stands in for another tool's FMI 3.0 FMU where the FMI 3.0 Reference FMUs cannot be had (CI).
   Variables (value references): 0 time; 1 u, a Float64 input; 2 y = u, a Float64 output with direct
   feedthrough; 3 period, a Float64 parameter (s, default 0.1); 4 steps, an Int32 output that counts
   the time events at period, 2 period, ... (a stair: each event is handled inside fmi3DoStep, as a
   co-simulation FMU without event mode must). Every other function returns fmi3Error. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi3Functions.h"

typedef struct {
    double time, u, period, start;
    int steps, initialized;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
} Model;

static fmi3Status refuse(fmi3Instance instance, const char *what) {
    Model *m = (Model *)instance;
    if (m && m->log) m->log(m->env, fmi3Error, "logStatusError", what);
    return fmi3Error;
}

const char *fmi3GetVersion(void) { return fmi3Version; }
fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean on, size_t n, const fmi3String c[]) {
    (void)instance, (void)on, (void)n, (void)c;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
                                          fmi3Boolean loggingOn, fmi3InstanceEnvironment env, fmi3LogMessageCallback log) {
    (void)name, (void)token, (void)resources, (void)visible, (void)loggingOn, (void)env, (void)log;
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String name, fmi3String token, fmi3String resources,
                                               fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment env,
                                               fmi3LogMessageCallback log, fmi3ClockUpdateCallback clock,
                                               fmi3LockPreemptionCallback lock, fmi3UnlockPreemptionCallback unlock) {
    (void)name, (void)token, (void)resources, (void)visible, (void)loggingOn, (void)env, (void)log;
    (void)clock, (void)lock, (void)unlock;
    return NULL;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
                                         fmi3Boolean loggingOn, fmi3Boolean eventModeUsed, fmi3Boolean earlyReturn,
                                         const fmi3ValueReference required[], size_t nRequired,
                                         fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
                                         fmi3IntermediateUpdateCallback update) {
    (void)name, (void)resources, (void)visible, (void)loggingOn, (void)earlyReturn, (void)required;
    (void)nRequired, (void)update;
    if (eventModeUsed || token == NULL || strcmp(token, "{6c1d3b0e-4b52-4a0c-9b9e-2f6a1f0c3e71}") != 0) {
        if (log) log(env, fmi3Error, "logStatusError", "wrong instantiationToken, or event mode asked for");
        return NULL;
    }
    Model *m = calloc(1, sizeof *m);
    if (m == NULL) return NULL;
    m->period = 0.1;
    m->env = env;
    m->log = log;
    return m;
}

void fmi3FreeInstance(fmi3Instance instance) { free(instance); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean tolDefined, fmi3Float64 tol,
                                       fmi3Float64 startTime, fmi3Boolean stopDefined, fmi3Float64 stop) {
    (void)tolDefined, (void)tol, (void)stopDefined, (void)stop;
    Model *m = (Model *)instance;
    m->time = m->start = startTime;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    Model *m = (Model *)instance;
    if (!(m->period > 0)) return refuse(instance, "period must be > 0");
    m->initialized = 1;
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    Model *m = (Model *)instance; /* FMI 3.0: only from Step Mode (or Event Mode), not from Initialization Mode */
    return m->initialized ? fmi3OK : refuse(instance, "fmi3Terminate: illegal call sequence (still initializing)");
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    Model *m = (Model *)instance;
    m->time = m->start = m->u = 0;
    m->period = 0.1;
    m->steps = m->initialized = 0;
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3Float64 v[], size_t nv) {
    Model *m = (Model *)instance;
    if (n != nv) return refuse(instance, "one value per value reference");
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
            case 0: v[i] = m->time; break;
            case 1: case 2: v[i] = m->u; break; /* y = u: direct feedthrough */
            case 3: v[i] = m->period; break;
            default: return refuse(instance, "no Float64 variable of that value reference");
        }
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3Float64 v[],
                          size_t nv) {
    Model *m = (Model *)instance;
    if (n != nv) return refuse(instance, "one value per value reference");
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 1) m->u = v[i];
        else if (vr[i] == 3 && !m->initialized) m->period = v[i];
        else return refuse(instance, "that variable cannot be set now");
    }
    return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3Int32 v[], size_t nv) {
    Model *m = (Model *)instance;
    if (n != nv) return refuse(instance, "one value per value reference");
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != 4) return refuse(instance, "no Int32 variable of that value reference");
        v[i] = m->steps;
    }
    return fmi3OK;
}

/* The time events at start + k period inside (t, t + h]: each one a step of the stair. */
fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noPrior, fmi3Boolean *event,
                      fmi3Boolean *terminate, fmi3Boolean *early, fmi3Float64 *last) {
    (void)noPrior;
    Model *m = (Model *)instance;
    double end = t + h;
    while (m->start + (m->steps + 1) * m->period <= end + 1e-12 * (1 + end)) m->steps++;
    m->time = end;
    *event = fmi3False, *terminate = fmi3False, *early = fmi3False, *last = end;
    return fmi3OK;
}

#define REFUSED(fname, params) \
    fmi3Status fname params { return refuse(instance, #fname " is not supported"); }
#define UNUSED_TYPE(fname, ctype, q) \
    fmi3Status fname(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, q ctype v[], size_t nv) { \
        (void)vr, (void)v, (void)nv; return n ? refuse(instance, #fname ": no such variable") : fmi3OK; }

UNUSED_TYPE(fmi3GetFloat32, fmi3Float32, ) UNUSED_TYPE(fmi3SetFloat32, fmi3Float32, const)
UNUSED_TYPE(fmi3GetInt8, fmi3Int8, ) UNUSED_TYPE(fmi3SetInt8, fmi3Int8, const)
UNUSED_TYPE(fmi3GetUInt8, fmi3UInt8, ) UNUSED_TYPE(fmi3SetUInt8, fmi3UInt8, const)
UNUSED_TYPE(fmi3GetInt16, fmi3Int16, ) UNUSED_TYPE(fmi3SetInt16, fmi3Int16, const)
UNUSED_TYPE(fmi3GetUInt16, fmi3UInt16, ) UNUSED_TYPE(fmi3SetUInt16, fmi3UInt16, const)
UNUSED_TYPE(fmi3SetInt32, fmi3Int32, const)
UNUSED_TYPE(fmi3GetUInt32, fmi3UInt32, ) UNUSED_TYPE(fmi3SetUInt32, fmi3UInt32, const)
UNUSED_TYPE(fmi3GetInt64, fmi3Int64, ) UNUSED_TYPE(fmi3SetInt64, fmi3Int64, const)
UNUSED_TYPE(fmi3GetUInt64, fmi3UInt64, ) UNUSED_TYPE(fmi3SetUInt64, fmi3UInt64, const)
UNUSED_TYPE(fmi3GetBoolean, fmi3Boolean, ) UNUSED_TYPE(fmi3SetBoolean, fmi3Boolean, const)
UNUSED_TYPE(fmi3GetString, fmi3String, ) UNUSED_TYPE(fmi3SetString, fmi3String, const)

REFUSED(fmi3GetBinary, (fmi3Instance instance, const fmi3ValueReference vr[], size_t n, size_t s[], fmi3Binary v[], size_t nv))
REFUSED(fmi3SetBinary, (fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const size_t s[], const fmi3Binary v[], size_t nv))
REFUSED(fmi3GetClock, (fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3Clock v[]))
REFUSED(fmi3SetClock, (fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3Clock v[]))
REFUSED(fmi3EnterEventMode, (fmi3Instance instance))
REFUSED(fmi3EnterStepMode, (fmi3Instance instance))
REFUSED(fmi3EnterConfigurationMode, (fmi3Instance instance))
REFUSED(fmi3ExitConfigurationMode, (fmi3Instance instance))
REFUSED(fmi3EvaluateDiscreteStates, (fmi3Instance instance))
REFUSED(fmi3UpdateDiscreteStates, (fmi3Instance instance, fmi3Boolean *a, fmi3Boolean *b, fmi3Boolean *c, fmi3Boolean *d, fmi3Boolean *e, fmi3Float64 *f))
REFUSED(fmi3GetNumberOfVariableDependencies, (fmi3Instance instance, fmi3ValueReference vr, size_t *n))
REFUSED(fmi3GetVariableDependencies, (fmi3Instance instance, fmi3ValueReference d, size_t a[], fmi3ValueReference b[], size_t c[], fmi3DependencyKind k[], size_t n))
REFUSED(fmi3GetFMUState, (fmi3Instance instance, fmi3FMUState *s))
REFUSED(fmi3SetFMUState, (fmi3Instance instance, fmi3FMUState s))
REFUSED(fmi3FreeFMUState, (fmi3Instance instance, fmi3FMUState *s))
REFUSED(fmi3SerializedFMUStateSize, (fmi3Instance instance, fmi3FMUState s, size_t *n))
REFUSED(fmi3SerializeFMUState, (fmi3Instance instance, fmi3FMUState s, fmi3Byte b[], size_t n))
REFUSED(fmi3DeserializeFMUState, (fmi3Instance instance, const fmi3Byte b[], size_t n, fmi3FMUState *s))
REFUSED(fmi3GetDirectionalDerivative, (fmi3Instance instance, const fmi3ValueReference a[], size_t na, const fmi3ValueReference b[], size_t nb, const fmi3Float64 c[], size_t nc, fmi3Float64 d[], size_t nd))
REFUSED(fmi3GetAdjointDerivative, (fmi3Instance instance, const fmi3ValueReference a[], size_t na, const fmi3ValueReference b[], size_t nb, const fmi3Float64 c[], size_t nc, fmi3Float64 d[], size_t nd))
REFUSED(fmi3GetIntervalDecimal, (fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3Float64 a[], fmi3IntervalQualifier q[]))
REFUSED(fmi3GetIntervalFraction, (fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3UInt64 a[], fmi3UInt64 b[], fmi3IntervalQualifier q[]))
REFUSED(fmi3GetShiftDecimal, (fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3Float64 a[]))
REFUSED(fmi3GetShiftFraction, (fmi3Instance instance, const fmi3ValueReference vr[], size_t n, fmi3UInt64 a[], fmi3UInt64 b[]))
REFUSED(fmi3SetIntervalDecimal, (fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3Float64 a[]))
REFUSED(fmi3SetIntervalFraction, (fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 a[], const fmi3UInt64 b[]))
REFUSED(fmi3SetShiftDecimal, (fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3Float64 a[]))
REFUSED(fmi3SetShiftFraction, (fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 a[], const fmi3UInt64 b[]))
REFUSED(fmi3GetOutputDerivatives, (fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3Int32 o[], fmi3Float64 v[], size_t nv))
REFUSED(fmi3ActivateModelPartition, (fmi3Instance instance, fmi3ValueReference c, fmi3Float64 t))
REFUSED(fmi3EnterContinuousTimeMode, (fmi3Instance instance))
REFUSED(fmi3CompletedIntegratorStep, (fmi3Instance instance, fmi3Boolean a, fmi3Boolean *b, fmi3Boolean *c))
REFUSED(fmi3SetTime, (fmi3Instance instance, fmi3Float64 t))
REFUSED(fmi3SetContinuousStates, (fmi3Instance instance, const fmi3Float64 x[], size_t n))
REFUSED(fmi3GetContinuousStateDerivatives, (fmi3Instance instance, fmi3Float64 x[], size_t n))
REFUSED(fmi3GetEventIndicators, (fmi3Instance instance, fmi3Float64 x[], size_t n))
REFUSED(fmi3GetContinuousStates, (fmi3Instance instance, fmi3Float64 x[], size_t n))
REFUSED(fmi3GetNominalsOfContinuousStates, (fmi3Instance instance, fmi3Float64 x[], size_t n))
REFUSED(fmi3GetNumberOfEventIndicators, (fmi3Instance instance, size_t *n))
REFUSED(fmi3GetNumberOfContinuousStates, (fmi3Instance instance, size_t *n))
