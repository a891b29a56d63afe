/* FMI 3.0 co-simulation interface of the exported plant (plant_fmu.h holds the plant).
 *
 * The same rules as fmi2_plant.c: inputs held over fmi3DoStep; a communication step is a
 * whole number of plant ticks, anything else fmi3Error; constants read, never set; a
 * non-finite input refused; value reference 0 is the independent variable `time`. FMI 3
 * gives no allocator callbacks: memory is the C library's (calloc / free).
 */
#include <math.h>

#include "fmi3Functions.h"
#include "plant_fmu.h"

typedef struct {
    plant_fmu_t plant;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
    int logging;
} instance_t;

static void say(const instance_t *c, fmi3Status status, const char *category, const char *msg)
{
    if (c->log != NULL && (c->logging || status != fmi3OK)) c->log(c->env, status, category, msg);
}

static fmi3Status refuse(fmi3Instance c, const char *what)
{
    char msg[200];
    snprintf(msg, sizeof msg, "%s", what);
    say((instance_t *)c, fmi3Error, "logStatusError", msg);
    return fmi3Error;
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n, const fmi3String cat[])
{
    (void)n;
    (void)cat;
    ((instance_t *)c)->logging = on ? 1 : 0;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
    fmi3Boolean logging, fmi3Boolean event_mode, fmi3Boolean early_return,
    const fmi3ValueReference required[], size_t n_required, fmi3InstanceEnvironment env,
    fmi3LogMessageCallback log, fmi3IntermediateUpdateCallback intermediate)
{
    (void)name;
    (void)visible;
    (void)event_mode;
    (void)early_return;
    (void)required;
    (void)n_required;
    (void)intermediate;
    if (token == NULL || strcmp(token, FMU_GUID) != 0) {
        if (log != NULL)
            log(env, fmi3Error, "logStatusError",
                "the instantiation token is not this FMU's (modelDescription.xml of another "
                "export?)");
        return NULL;
    }
    instance_t *c = (instance_t *)calloc(1, sizeof *c);
    if (c == NULL) return NULL;
    c->env = env;
    c->log = log;
    c->logging = logging ? 1 : 0;
    c->plant.dealloc = free;
    char msg[512];
    if (!pf_load_hull(&c->plant, resources, calloc, msg, sizeof msg)) {
        say(c, fmi3Error, "logStatusError", msg);
        free(c);
        return NULL;
    }
    pf_reset(&c->plant);
    return c;
}

void fmi3FreeInstance(fmi3Instance c)
{
    instance_t *x = (instance_t *)c;
    if (x == NULL) return;
    free(x->plant.hull);
    free(x);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean tol_defined, fmi3Float64 tol,
                                       fmi3Float64 start, fmi3Boolean stop_defined,
                                       fmi3Float64 stop)
{
    (void)tol_defined;
    (void)tol;
    (void)stop_defined;
    (void)stop;
    if (start != 0.0) return refuse(c, "the plant starts at rest at t = 0 (startTime must be 0)");
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c) { (void)c; return fmi3OK; }
fmi3Status fmi3EnterStepMode(fmi3Instance c) { (void)c; return fmi3OK; }
fmi3Status fmi3Terminate(fmi3Instance c) { (void)c; return fmi3OK; }

fmi3Status fmi3Reset(fmi3Instance c)
{
    pf_reset(&((instance_t *)c)->plant);
    return fmi3OK;
}

static fmi3Status unknown(fmi3Instance c, const char *what, fmi3ValueReference vr)
{
    char msg[128];
    snprintf(msg, sizeof msg, "%s: no variable of value reference %u", what, (unsigned)vr);
    return refuse(c, msg);
}

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                          fmi3Float64 v[], size_t nv)
{
    instance_t *x = (instance_t *)c;
    if (nv < n) return refuse(c, "fmi3GetFloat64: fewer values than value references");
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == 0) { /* time */
            v[i] = (double)x->plant.tick * FMU_DT_S;
            continue;
        }
        if (!pf_get_real(&x->plant, vr[i], &v[i])) return unknown(c, "fmi3GetFloat64", vr[i]);
    }
    return fmi3OK;
}

fmi3Status fmi3GetInt64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Int64 v[],
                        size_t nv)
{
    instance_t *x = (instance_t *)c;
    if (nv < n) return refuse(c, "fmi3GetInt64: fewer values than value references");
    for (size_t i = 0; i < n; i++) {
        long long k;
        if (!pf_get_integer(&x->plant, vr[i], &k)) return unknown(c, "fmi3GetInt64", vr[i]);
        v[i] = (fmi3Int64)k;
    }
    return fmi3OK;
}

fmi3Status fmi3GetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                          fmi3Boolean v[], size_t nv)
{
    if (nv < n) return refuse(c, "fmi3GetBoolean: fewer values than value references");
    for (size_t i = 0; i < n; i++) {
        int b;
        if (!pf_get_boolean(vr[i], &b)) return unknown(c, "fmi3GetBoolean", vr[i]);
        v[i] = b ? fmi3True : fmi3False;
    }
    return fmi3OK;
}

fmi3Status fmi3GetString(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                         fmi3String v[], size_t nv)
{
    if (nv < n) return refuse(c, "fmi3GetString: fewer values than value references");
    for (size_t i = 0; i < n; i++) {
        v[i] = pf_get_string(vr[i]);
        if (v[i] == NULL) return unknown(c, "fmi3GetString", vr[i]);
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                          const fmi3Float64 v[], size_t nv)
{
    instance_t *x = (instance_t *)c;
    char msg[160];
    if (nv < n) return refuse(c, "fmi3SetFloat64: fewer values than value references");
    for (size_t i = 0; i < n; i++) { /* check all first: a refused call changes nothing */
        if (vr[i] != VR_TAU_AZ_CMD && vr[i] != VR_TAU_EL_CMD) {
            snprintf(msg, sizeof msg, "value reference %u is not an input: the plant's values "
                     "are fixed at export (hil fmu-export)", (unsigned)vr[i]);
            return refuse(c, msg);
        }
        if (!isfinite(v[i])) {
            snprintf(msg, sizeof msg, "%s = %g refused: a torque demand must be finite",
                     vr[i] == VR_TAU_AZ_CMD ? "tau_az_cmd" : "tau_el_cmd", v[i]);
            return refuse(c, msg);
        }
    }
    for (size_t i = 0; i < n; i++) x->plant.cmd[vr[i] == VR_TAU_AZ_CMD ? 0 : 1] = v[i];
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean no_prior,
                      fmi3Boolean *event_needed, fmi3Boolean *terminate, fmi3Boolean *early,
                      fmi3Float64 *last_time)
{
    instance_t *x = (instance_t *)c;
    (void)t;
    (void)no_prior;
    const double ticks = h / FMU_DT_S;
    const double n = floor(ticks + 0.5);
    if (!(n >= 1.0) || fabs(ticks - n) > 1e-6 || n > 1e9) {
        char msg[200];
        snprintf(msg, sizeof msg, "communication step %.17g s refused: it must be a whole "
                 "number of the plant's ticks of %.17g s", h, FMU_DT_S);
        return refuse(c, msg);
    }
    for (long k = 0; k < (long)n; k++) pf_tick(&x->plant);
    *event_needed = fmi3False;
    *terminate = fmi3False;
    *early = fmi3False;
    *last_time = (double)x->plant.tick * FMU_DT_S;
    return fmi3OK;
}

/* ---- everything this FMU does not offer: fmi3Error and a log line ------------------------
 * (the library must still export every function of the standard) */
#if defined(__GNUC__)
#pragma GCC diagnostic ignored "-Wunused-parameter"
#endif
#define NOT_OFFERED(name) return refuse(c, #name " is not supported by this FMU")

fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String res,
                                          fmi3Boolean visible, fmi3Boolean logging,
                                          fmi3InstanceEnvironment env,
                                          fmi3LogMessageCallback log)
{
    if (log != NULL) log(env, fmi3Error, "logStatusError", "this FMU is co-simulation only");
    return NULL;
}
fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String name, fmi3String token, fmi3String res, fmi3Boolean visible,
    fmi3Boolean logging, fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
    fmi3ClockUpdateCallback clock, fmi3LockPreemptionCallback lock,
    fmi3UnlockPreemptionCallback unlock)
{
    if (log != NULL) log(env, fmi3Error, "logStatusError", "this FMU is co-simulation only");
    return NULL;
}
fmi3Status fmi3EnterEventMode(fmi3Instance c) { NOT_OFFERED(fmi3EnterEventMode); }

#define GET_SET_NOT_OFFERED(T, Get, Set)                                                      \
    fmi3Status Get(fmi3Instance c, const fmi3ValueReference vr[], size_t n, T v[], size_t nv) \
    {                                                                                         \
        NOT_OFFERED(Get);                                                                     \
    }                                                                                         \
    fmi3Status Set(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const T v[],      \
                   size_t nv)                                                                 \
    {                                                                                         \
        if (n == 0) return fmi3OK;                                                            \
        NOT_OFFERED(Set);                                                                     \
    }
GET_SET_NOT_OFFERED(fmi3Float32, fmi3GetFloat32, fmi3SetFloat32)
GET_SET_NOT_OFFERED(fmi3Int8, fmi3GetInt8, fmi3SetInt8)
GET_SET_NOT_OFFERED(fmi3UInt8, fmi3GetUInt8, fmi3SetUInt8)
GET_SET_NOT_OFFERED(fmi3Int16, fmi3GetInt16, fmi3SetInt16)
GET_SET_NOT_OFFERED(fmi3UInt16, fmi3GetUInt16, fmi3SetUInt16)
GET_SET_NOT_OFFERED(fmi3Int32, fmi3GetInt32, fmi3SetInt32)
GET_SET_NOT_OFFERED(fmi3UInt32, fmi3GetUInt32, fmi3SetUInt32)
GET_SET_NOT_OFFERED(fmi3UInt64, fmi3GetUInt64, fmi3SetUInt64)

static fmi3Status fixed(fmi3Instance c, size_t n, const char *what)
{
    char msg[160];
    if (n == 0) return fmi3OK;
    snprintf(msg, sizeof msg, "%s: no variable of this type can be set (the plant's values "
             "are fixed at export)", what);
    return refuse(c, msg);
}
fmi3Status fmi3SetInt64(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                        const fmi3Int64 v[], size_t nv) { return fixed(c, n, "fmi3SetInt64"); }
fmi3Status fmi3SetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                          const fmi3Boolean v[], size_t nv)
{
    return fixed(c, n, "fmi3SetBoolean");
}
fmi3Status fmi3SetString(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                         const fmi3String v[], size_t nv)
{
    return fixed(c, n, "fmi3SetString");
}
fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                         size_t sizes[], fmi3Binary v[], size_t nv) { NOT_OFFERED(fmi3GetBinary); }
fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                         const size_t sizes[], const fmi3Binary v[], size_t nv)
{
    return fixed(c, n, "fmi3SetBinary");
}
fmi3Status fmi3GetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Clock v[])
{
    NOT_OFFERED(fmi3GetClock);
}
fmi3Status fmi3SetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                        const fmi3Clock v[]) { NOT_OFFERED(fmi3SetClock); }
fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance c, fmi3ValueReference vr,
                                               size_t *n)
{
    NOT_OFFERED(fmi3GetNumberOfVariableDependencies);
}
fmi3Status fmi3GetVariableDependencies(fmi3Instance c, fmi3ValueReference d, size_t ed[],
                                       fmi3ValueReference ind[], size_t ei[],
                                       fmi3DependencyKind k[], size_t n)
{
    NOT_OFFERED(fmi3GetVariableDependencies);
}
fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *s) { NOT_OFFERED(fmi3GetFMUState); }
fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState s) { NOT_OFFERED(fmi3SetFMUState); }
fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *s) { NOT_OFFERED(fmi3FreeFMUState); }
fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState s, size_t *n)
{
    NOT_OFFERED(fmi3SerializedFMUStateSize);
}
fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState s, fmi3Byte b[], size_t n)
{
    NOT_OFFERED(fmi3SerializeFMUState);
}
fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte b[], size_t n,
                                   fmi3FMUState *s) { NOT_OFFERED(fmi3DeserializeFMUState); }
fmi3Status fmi3GetDirectionalDerivative(fmi3Instance c, const fmi3ValueReference u[], size_t nu,
                                        const fmi3ValueReference k[], size_t nk,
                                        const fmi3Float64 seed[], size_t ns,
                                        fmi3Float64 sens[], size_t nsens)
{
    NOT_OFFERED(fmi3GetDirectionalDerivative);
}
fmi3Status fmi3GetAdjointDerivative(fmi3Instance c, const fmi3ValueReference u[], size_t nu,
                                    const fmi3ValueReference k[], size_t nk,
                                    const fmi3Float64 seed[], size_t ns, fmi3Float64 sens[],
                                    size_t nsens) { NOT_OFFERED(fmi3GetAdjointDerivative); }
fmi3Status fmi3EnterConfigurationMode(fmi3Instance c) { NOT_OFFERED(fmi3EnterConfigurationMode); }
fmi3Status fmi3ExitConfigurationMode(fmi3Instance c) { NOT_OFFERED(fmi3ExitConfigurationMode); }
fmi3Status fmi3GetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                  fmi3Float64 iv[], fmi3IntervalQualifier q[])
{
    NOT_OFFERED(fmi3GetIntervalDecimal);
}
fmi3Status fmi3GetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                   fmi3UInt64 cnt[], fmi3UInt64 res[],
                                   fmi3IntervalQualifier q[])
{
    NOT_OFFERED(fmi3GetIntervalFraction);
}
fmi3Status fmi3GetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                               fmi3Float64 s[]) { NOT_OFFERED(fmi3GetShiftDecimal); }
fmi3Status fmi3GetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                fmi3UInt64 cnt[], fmi3UInt64 res[])
{
    NOT_OFFERED(fmi3GetShiftFraction);
}
fmi3Status fmi3SetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                  const fmi3Float64 iv[]) { NOT_OFFERED(fmi3SetIntervalDecimal); }
fmi3Status fmi3SetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                   const fmi3UInt64 cnt[], const fmi3UInt64 res[])
{
    NOT_OFFERED(fmi3SetIntervalFraction);
}
fmi3Status fmi3SetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                               const fmi3Float64 s[]) { NOT_OFFERED(fmi3SetShiftDecimal); }
fmi3Status fmi3SetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                const fmi3UInt64 cnt[], const fmi3UInt64 res[])
{
    NOT_OFFERED(fmi3SetShiftFraction);
}
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance c) { NOT_OFFERED(fmi3EvaluateDiscreteStates); }
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *a, fmi3Boolean *b,
                                    fmi3Boolean *d, fmi3Boolean *e, fmi3Boolean *f,
                                    fmi3Float64 *g) { NOT_OFFERED(fmi3UpdateDiscreteStates); }
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) { NOT_OFFERED(fmi3EnterContinuousTimeMode); }
fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean np, fmi3Boolean *e,
                                       fmi3Boolean *t) { NOT_OFFERED(fmi3CompletedIntegratorStep); }
fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 t) { NOT_OFFERED(fmi3SetTime); }
fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 x[], size_t n)
{
    NOT_OFFERED(fmi3SetContinuousStates);
}
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 d[], size_t n)
{
    NOT_OFFERED(fmi3GetContinuousStateDerivatives);
}
fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 e[], size_t n)
{
    NOT_OFFERED(fmi3GetEventIndicators);
}
fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t n)
{
    NOT_OFFERED(fmi3GetContinuousStates);
}
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t n)
{
    NOT_OFFERED(fmi3GetNominalsOfContinuousStates);
}
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *n)
{
    NOT_OFFERED(fmi3GetNumberOfEventIndicators);
}
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *n)
{
    NOT_OFFERED(fmi3GetNumberOfContinuousStates);
}
fmi3Status fmi3GetOutputDerivatives(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                    const fmi3Int32 o[], fmi3Float64 v[], size_t nv)
{
    NOT_OFFERED(fmi3GetOutputDerivatives);
}
fmi3Status fmi3ActivateModelPartition(fmi3Instance c, fmi3ValueReference clock, fmi3Float64 t)
{
    NOT_OFFERED(fmi3ActivateModelPartition);
}
