/* A foreign FMU: an FMI 2.0 co-simulation sensor written in C against the standard's headers only,
 * with the same variables and the same behaviour (noise aside) as flexfmu's Sensor (see
 * flexfmu/models/sensor.py): sample-and-hold at sample_period (every step when 0), transport
 * delay, gain, offset, round-to-nearest-even quantization and saturation. tests/test_foreign.py
 * compiles it, packs it with a modelDescription.xml and swaps it in for the Sensor FMU. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define EPS 1e-9
#define QUEUE 8192

enum { SAMPLE_PERIOD, DELAY, GAIN, OFFSET, QUANTIZATION, SAT_MIN, SAT_MAX, TRUE_VALUE, MEASURED, NVARS };

typedef struct {
    double v[NVARS];
    double start, time;
    long next_k;
    int has_pending;
    long pending_k;
    double pending_t;
    double release[QUEUE], value[QUEUE];
    int head, count;
    double shown;
    int stale, initializing;
} Sensor;

static double measure(Sensor *s, double u) {
    double y = s->v[GAIN] * u + s->v[OFFSET];
    if (s->v[QUANTIZATION] > 0) y = s->v[QUANTIZATION] * nearbyint(y / s->v[QUANTIZATION]);
    if (y < s->v[SAT_MIN]) y = s->v[SAT_MIN];
    if (y > s->v[SAT_MAX]) y = s->v[SAT_MAX];
    return y;
}

static double instant(Sensor *s, long k, double now) {
    return s->v[SAMPLE_PERIOD] == 0 ? now : s->start + k * s->v[SAMPLE_PERIOD];
}

static void update_outputs(Sensor *s, double time) {
    if (!s->has_pending) {
        double t_k = instant(s, s->next_k, time);
        if (t_k <= time + EPS) {
            s->has_pending = 1;
            s->pending_k = s->next_k;
            s->pending_t = t_k;
        }
    }
    double value = s->shown;
    for (int i = 0; i < s->count; i++) {
        int j = (s->head + i) % QUEUE;
        if (s->release[j] > time + EPS) break;
        value = s->value[j];
    }
    if (s->has_pending && s->pending_t + s->v[DELAY] <= time + EPS) value = measure(s, s->v[TRUE_VALUE]);
    s->v[MEASURED] = value;
}

static void commit(Sensor *s, long k, double t_k) {
    int j = (s->head + s->count) % QUEUE;
    s->release[j] = t_k + s->v[DELAY];
    s->value[j] = measure(s, s->v[TRUE_VALUE]);
    if (s->count < QUEUE) s->count++;
    s->next_k = k + 1;
}

static void initialize(Sensor *s) {
    s->next_k = 0;
    s->count = s->head = 0;
    s->has_pending = 0;
    s->shown = measure(s, s->v[TRUE_VALUE]);
    update_outputs(s, s->start);
}

static void refresh(Sensor *s) {
    if (!s->stale) return;
    if (s->initializing) initialize(s);
    else update_outputs(s, s->time);
    s->stale = 0;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) { return fmi2OK; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    if (type != fmi2CoSimulation) return NULL;
    Sensor *s = calloc(1, sizeof *s);
    if (!s) return NULL;
    s->v[GAIN] = 1.0;
    s->v[SAT_MIN] = -1e12;
    s->v[SAT_MAX] = 1e12;
    s->stale = 1;
    return s;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stopDef, fmi2Real stop) {
    Sensor *s = c;
    s->start = s->time = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Sensor *s = c;
    s->initializing = 1;
    s->stale = 1;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Sensor *s = c;
    initialize(s);
    s->initializing = 0;
    s->stale = 0;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { return fmi2Error; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    Sensor *s = c;
    refresh(s);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= NVARS) return fmi2Error;
        value[i] = s->v[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    Sensor *s = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= MEASURED) return fmi2Error;
        s->v[vr[i]] = value[i];
    }
    s->stale = 1;
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noPrior) {
    Sensor *s = c;
    s->time = t;
    update_outputs(s, t);
    if (s->has_pending) {
        commit(s, s->pending_k, s->pending_t);
        s->has_pending = 0;
    }
    double end = t + h;
    if (s->v[SAMPLE_PERIOD] > 0)
        while (instant(s, s->next_k, end) < end - EPS) commit(s, s->next_k, instant(s, s->next_k, end));
    while (s->count > 0 && s->release[s->head] <= end + EPS) {
        s->shown = s->value[s->head];
        s->head = (s->head + 1) % QUEUE;
        s->count--;
    }
    s->time = end;
    s->stale = 1;
    return fmi2OK;
}

/* Not needed by this FMU: */
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) { return fmi2Error; }
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) { return fmi2Error; }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) { return fmi2Error; }
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) { return fmi2Error; }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) { return fmi2Error; }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) { return fmi2Error; }
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { return fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { return fmi2Error; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { return fmi2Error; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) { return fmi2Error; }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) { return fmi2Error; }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) { return fmi2Error; }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[]) {
    return fmi2Error;
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real v[]) { return fmi2Error; }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real v[]) { return fmi2Error; }
fmi2Status fmi2CancelStep(fmi2Component c) { return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) { return fmi2Error; }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) { return fmi2Error; }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) { return fmi2Error; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) { return fmi2Error; }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) { return fmi2Error; }
