/* FMI 2.0 co-simulation interface of the exported plant (plant_fmu.h holds the plant).
 *
 * The rules of the standard this implements, where they shape the code:
 *   - inputs are set before fmi2DoStep and held over it (the plant holds its torque demand
 *     over a tick); a communication step is a whole number of plant ticks, anything else
 *     is refused with fmi2Error (the plant's lag and RK4 are those of one tick length);
 *   - constants (every value fixed at export) can be read but not set;
 *   - a non-finite input is refused with fmi2Error, the state left as it was;
 *   - memory comes from the environment's allocateMemory / freeMemory.
 */
#include <math.h>

#include "fmi2Functions.h"
#include "plant_fmu.h"

typedef struct {
    plant_fmu_t plant;
    fmi2CallbackFunctions cb;
    fmi2String name;
    int logging;
    int initialised;
} instance_t;

/* The message goes as the format itself, its '%' doubled: a logger that does not expand
 * variadic arguments (a binding's, e.g. FMPy's in Python) still reads the text. */
static void log_to(const fmi2CallbackFunctions *cb, fmi2String name, fmi2Status status,
                   const char *category, const char *msg)
{
    char fmt[1024];
    size_t k = 0;
    for (const char *s = msg; *s && k + 2 < sizeof fmt; s++) {
        if (*s == '%') fmt[k++] = '%';
        fmt[k++] = *s;
    }
    fmt[k] = 0;
    if (cb->logger != NULL) cb->logger(cb->componentEnvironment, name, status, category, fmt);
}

static void say(instance_t *c, fmi2Status status, const char *category, const char *msg)
{
    if (c->logging || status != fmi2OK) log_to(&c->cb, c->name, status, category, msg);
}

/* ---- common functions ------------------------------------------------------------- */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[])
{
    (void)n;
    (void)cat;
    ((instance_t *)c)->logging = on ? 1 : 0;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *cb,
                              fmi2Boolean visible, fmi2Boolean logging)
{
    (void)visible;
    if (cb == NULL || cb->allocateMemory == NULL || cb->freeMemory == NULL) return NULL;
    char msg[512];
    if (type != fmi2CoSimulation || guid == NULL || strcmp(guid, FMU_GUID) != 0) {
        log_to(cb, name, fmi2Error, "logStatusError", type != fmi2CoSimulation
               ? "this FMU has a co-simulation interface only"
               : "the GUID is not this FMU's (modelDescription.xml of another export?)");
        return NULL;
    }
    instance_t *c = (instance_t *)cb->allocateMemory(1, sizeof *c);
    if (c == NULL) return NULL;
    c->cb = *cb;
    c->name = name;
    c->logging = logging ? 1 : 0;
    c->initialised = 0;
    c->plant.dealloc = cb->freeMemory;
    char dir[4096];
    if (resources != NULL && !pf_uri_to_path(resources, dir, sizeof dir)) {
        say(c, fmi2Error, "logStatusError", "the resource location is too long");
        cb->freeMemory(c);
        return NULL;
    }
    if (!pf_load_hull(&c->plant, resources ? dir : NULL, cb->allocateMemory, msg,
                      sizeof msg)) {
        say(c, fmi2Error, "logStatusError", msg);
        cb->freeMemory(c);
        return NULL;
    }
    pf_reset(&c->plant);
    return c;
}

void fmi2FreeInstance(fmi2Component c)
{
    instance_t *x = (instance_t *)c;
    if (x == NULL) return;
    if (x->plant.hull != NULL) x->cb.freeMemory(x->plant.hull);
    x->cb.freeMemory(x);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol,
                               fmi2Real start, fmi2Boolean stop_defined, fmi2Real stop)
{
    (void)tol_defined;
    (void)tol;
    (void)stop_defined;
    (void)stop;
    if (start != 0.0) {
        say((instance_t *)c, fmi2Error, "logStatusError",
              "the plant starts at rest at t = 0 (startTime must be 0)");
        return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    ((instance_t *)c)->initialised = 1;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2Reset(fmi2Component c)
{
    instance_t *x = (instance_t *)c;
    pf_reset(&x->plant);
    x->initialised = 0;
    return fmi2OK;
}

/* ---- getters and setters ---------------------------------------------------------- */
static fmi2Status unknown(instance_t *c, const char *what, fmi2ValueReference vr)
{
    char msg[128];
    snprintf(msg, sizeof msg, "%s: no variable of value reference %u", what, (unsigned)vr);
    say(c, fmi2Error, "logStatusError", msg);
    return fmi2Error;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{
    instance_t *x = (instance_t *)c;
    for (size_t i = 0; i < n; i++)
        if (!pf_get_real(&x->plant, vr[i], &v[i])) return unknown(x, "fmi2GetReal", vr[i]);
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Integer v[])
{
    instance_t *x = (instance_t *)c;
    for (size_t i = 0; i < n; i++) {
        long long k;
        if (!pf_get_integer(&x->plant, vr[i], &k)) return unknown(x, "fmi2GetInteger", vr[i]);
        v[i] = (fmi2Integer)k;
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Boolean v[])
{
    for (size_t i = 0; i < n; i++) {
        int b;
        if (!pf_get_boolean(vr[i], &b)) return unknown((instance_t *)c, "fmi2GetBoolean", vr[i]);
        v[i] = b ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         fmi2String v[])
{
    for (size_t i = 0; i < n; i++) {
        v[i] = pf_get_string(vr[i]);
        if (v[i] == NULL) return unknown((instance_t *)c, "fmi2GetString", vr[i]);
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real v[])
{
    instance_t *x = (instance_t *)c;
    char msg[160];
    for (size_t i = 0; i < n; i++) { /* check all first: a refused call changes nothing */
        if (vr[i] != VR_TAU_AZ_CMD && vr[i] != VR_TAU_EL_CMD) {
            snprintf(msg, sizeof msg, "value reference %u is not an input: the plant's values "
                     "are fixed at export (hil fmu-export)", (unsigned)vr[i]);
            say(x, fmi2Error, "logStatusError", msg);
            return fmi2Error;
        }
        if (!isfinite(v[i])) {
            snprintf(msg, sizeof msg, "%s = %g refused: a torque demand must be finite",
                     vr[i] == VR_TAU_AZ_CMD ? "tau_az_cmd" : "tau_el_cmd", v[i]);
            say(x, fmi2Error, "logStatusError", msg);
            return fmi2Error;
        }
    }
    for (size_t i = 0; i < n; i++) x->plant.cmd[vr[i] == VR_TAU_AZ_CMD ? 0 : 1] = v[i];
    return fmi2OK;
}

static fmi2Status not_settable(fmi2Component c, const char *what)
{
    char msg[160];
    snprintf(msg, sizeof msg, "%s: this FMU has no settable variable of that type (its values "
             "are fixed at export)", what);
    say((instance_t *)c, fmi2Error, "logStatusError", msg);
    return fmi2Error;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer v[])
{
    (void)vr;
    (void)v;
    return n ? not_settable(c, "fmi2SetInteger") : fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Boolean v[])
{
    (void)vr;
    (void)v;
    return n ? not_settable(c, "fmi2SetBoolean") : fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         const fmi2String v[])
{
    (void)vr;
    (void)v;
    return n ? not_settable(c, "fmi2SetString") : fmi2OK;
}

/* ---- what this FMU does not offer (its capability flags say so) -------------------- */
static fmi2Status unsupported(fmi2Component c, const char *what)
{
    char msg[128];
    snprintf(msg, sizeof msg, "%s is not supported by this FMU", what);
    say((instance_t *)c, fmi2Error, "logStatusError", msg);
    return fmi2Error;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s)
{
    (void)s;
    return unsupported(c, "fmi2GetFMUstate");
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s)
{
    (void)s;
    return unsupported(c, "fmi2SetFMUstate");
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s)
{
    (void)s;
    return unsupported(c, "fmi2FreeFMUstate");
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n)
{
    (void)s;
    (void)n;
    return unsupported(c, "fmi2SerializedFMUstateSize");
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n)
{
    (void)s;
    (void)b;
    (void)n;
    return unsupported(c, "fmi2SerializeFMUstate");
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                   fmi2FMUstate *s)
{
    (void)b;
    (void)n;
    (void)s;
    return unsupported(c, "fmi2DeSerializeFMUstate");
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real dv[], fmi2Real dz[])
{
    (void)u;
    (void)nu;
    (void)z;
    (void)nz;
    (void)dv;
    (void)dz;
    return unsupported(c, "fmi2GetDirectionalDerivative");
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real v[])
{
    (void)vr;
    (void)n;
    (void)order;
    (void)v;
    return unsupported(c, "fmi2SetRealInputDerivatives");
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t n, const fmi2Integer order[], fmi2Real v[])
{
    (void)vr;
    (void)n;
    (void)order;
    (void)v;
    return unsupported(c, "fmi2GetRealOutputDerivatives");
}

/* ---- co-simulation ---------------------------------------------------------------- */
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior)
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
        say(x, fmi2Error, "logStatusError", msg);
        return fmi2Error;
    }
    for (long k = 0; k < (long)n; k++) pf_tick(&x->plant);
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { return unsupported(c, "fmi2CancelStep"); }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v)
{
    (void)k;
    (void)v;
    return unsupported(c, "fmi2GetStatus");
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v)
{
    instance_t *x = (instance_t *)c;
    if (k == fmi2LastSuccessfulTime) {
        *v = (double)x->plant.tick * FMU_DT_S;
        return fmi2OK;
    }
    return unsupported(c, "fmi2GetRealStatus of this kind");
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v)
{
    (void)k;
    (void)v;
    return unsupported(c, "fmi2GetIntegerStatus");
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v)
{
    (void)k;
    (void)v;
    return unsupported(c, "fmi2GetBooleanStatus");
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v)
{
    (void)k;
    (void)v;
    return unsupported(c, "fmi2GetStringStatus");
}
