/* A purpose-built plant FMU (FMI 2.0 co-simulation) for tests/fmi: two damped inertias
 * J q'' = tau - c q' (explicit Euler, 10 substeps a step), hull pitch added where the hull
 * is fed in. Built by tests/fmi/toy.py with -D switches that make it misbehave:
 *   OUT_SCALE   factor on every angle / rate output (57.29... for an FMU in deg)
 *   FAIL_AFTER  doStep returns fmi2Error, with a log line, from that step on
 *   NAN_AFTER   the outputs are NaN from that step on
 *   STEP_S      any other communication step is refused (fmi2Error, a log line)
 * Self-contained: its own few FMI 2 types, every fmi2 function FMPy loads (the unused ones
 * return fmi2Error). Value references are fixed; the model description is toy.py's. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define EXPORT __attribute__((visibility("default")))
typedef void *fmi2Component;
typedef int fmi2Status; /* 0 ok, 3 error */
typedef void (*fmi2Logger)(void *env, const char *name, fmi2Status s, const char *cat,
                           const char *msg, ...);
typedef struct {
    fmi2Logger logger;
    void *allocate, *free_, *step_finished, *env;
} fmi2Callbacks;

#ifndef OUT_SCALE
#define OUT_SCALE 1.0
#endif

typedef struct {
    double tau[2], q[2], w[2], hull_pitch, hull_pitch_rate, t;
    long steps;
    fmi2Logger log;
    void *env;
} Toy;

static void say(Toy *m, const char *text) {
    if (m->log) m->log(m->env, "toy", 3, "logError", text);
}

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }
EXPORT fmi2Component fmi2Instantiate(const char *n, int kind, const char *guid,
                                     const char *res, const fmi2Callbacks *cb, int vis,
                                     int log) {
    Toy *m = calloc(1, sizeof(Toy));
    (void)n; (void)kind; (void)guid; (void)res; (void)vis; (void)log;
    if (m && cb) { m->log = cb->logger; m->env = cb->env; }
    return m;
}
EXPORT void fmi2FreeInstance(fmi2Component c) { free(c); }
EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, int a, double b, double t0, int d,
                                      double e) {
    (void)a; (void)b; (void)d; (void)e; ((Toy *)c)->t = t0; return 0;
}
EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return 0; }
EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) { (void)c; return 0; }
EXPORT fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return 0; }
EXPORT fmi2Status fmi2Reset(fmi2Component c) { (void)c; return 3; }

static double output(Toy *m, unsigned vr) {
    double k = OUT_SCALE;
#ifdef NAN_AFTER
    if (m->steps >= NAN_AFTER && vr >= 2 && vr <= 7) return NAN;
#endif
    switch (vr) {
    case 0: case 1: return m->tau[vr];
    case 2: case 3: return k * m->q[vr - 2];
    case 4: return k * m->w[0];
    case 5: return k * (m->w[1] + m->hull_pitch_rate);
    case 6: return k * m->q[0];
    case 7: return k * (m->q[1] + m->hull_pitch);
    case 8: return m->hull_pitch;
    case 9: return m->hull_pitch_rate;
    case 11: return 50.0;
    default: return 0.0;
    }
}
EXPORT fmi2Status fmi2GetReal(fmi2Component c, const unsigned *vr, size_t n, double *v) {
    for (size_t i = 0; i < n; i++) v[i] = output((Toy *)c, vr[i]);
    return 0;
}
EXPORT fmi2Status fmi2SetReal(fmi2Component c, const unsigned *vr, size_t n, const double *v) {
    Toy *m = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] < 2) m->tau[vr[i]] = v[i];
        else if (vr[i] == 8) m->hull_pitch = v[i];
        else if (vr[i] == 9) m->hull_pitch_rate = v[i];
        else { say(m, "not an input"); return 3; }
    }
    return 0;
}
EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const unsigned *vr, size_t n, int *v) {
    for (size_t i = 0; i < n; i++) v[i] = vr[i] == 10 ? (int)((Toy *)c)->steps : 0;
    return 0;
}
EXPORT fmi2Status fmi2DoStep(fmi2Component c, double t, double h, int no_set) {
    Toy *m = c;
    (void)t; (void)no_set;
#ifdef STEP_S
    if (fabs(h - STEP_S) > 1e-12) {
        char text[120];
        snprintf(text, sizeof text, "toy: step %g s refused, it steps %g s only", h, STEP_S);
        say(m, text);
        return 3;
    }
#endif
#ifdef FAIL_AFTER
    if (m->steps >= FAIL_AFTER) {
        say(m, "toy: the solver diverged (injected)");
        return 3;
    }
#endif
    for (int s = 0; s < 10; s++)
        for (int a = 0; a < 2; a++) {
            double acc = (m->tau[a] - 5.0 * m->w[a]) / 50.0;
            m->q[a] += 0.1 * h * m->w[a];
            m->w[a] += 0.1 * h * acc;
        }
    m->t += h;
    m->steps++;
    return 0;
}

#define STUB(name) EXPORT fmi2Status name(void) { return 3; }
STUB(fmi2SetDebugLogging) STUB(fmi2GetBoolean) STUB(fmi2GetString) STUB(fmi2SetInteger)
STUB(fmi2SetBoolean) STUB(fmi2SetString) STUB(fmi2GetFMUstate) STUB(fmi2SetFMUstate)
STUB(fmi2FreeFMUstate) STUB(fmi2SerializedFMUstateSize) STUB(fmi2SerializeFMUstate)
STUB(fmi2DeSerializeFMUstate) STUB(fmi2GetDirectionalDerivative)
STUB(fmi2SetRealInputDerivatives) STUB(fmi2GetRealOutputDerivatives) STUB(fmi2CancelStep)
STUB(fmi2GetStatus) STUB(fmi2GetRealStatus) STUB(fmi2GetIntegerStatus)
STUB(fmi2GetBooleanStatus) STUB(fmi2GetStringStatus)
