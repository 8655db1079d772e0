/*
 * chain_vehicle.c: a vehicle FMU written in plain C (FMI 2.0 co-simulation), independent of
 * wheelrail and of pythonfmu: "their" vehicle for tests/test_vehicle_fmu_c.py.
 *
 * Model: the paper's chain of three masses (wheel m_wheel, bogie m_bogie, body m_body; springs
 * k_primary, k_secondary; dashpots c_primary, c_secondary) on a Hertz contact
 * F_c = C_H max(0, z_rail - z_wheel)^1.5 (upward force on the wheel).  The static load
 * (m_wheel + m_bogie + m_body) g acts at the wheel (the paper's Eq. 8: sprung masses weightless).
 *
 * Conventions, deliberately not wheelrail's: heights z (not deflections), UPWARD positive; the
 * input z_rail is the height of the rail surface under the wheel [m]; the output F_rail is the
 * force of the wheel on the rail, upward positive, in kN (so it is -F_c / 1000).
 *
 * Scheme (its own, ordinary): the input set before fmi2DoStep(t, h) is held over the step
 * (standard FMI semantics), and so is the contact force computed at t from the state at t and
 * that input; the three masses are advanced over the step by classical RK4 with sub-steps of at
 * most 1e-4 s.  Between steps the outputs are computed from the current state and the input
 * just set, so F_rail depends directly on z_rail (declared in ModelStructure).
 *
 * Built with -DNO_FEEDTHROUGH, the force read between steps is that of the input held over the
 * last step instead (no direct feedthrough: what an FMU declaring none does).
 *
 * Built with -DHONOUR_DERIVATIVES (an FMU declaring canInterpolateInputs="true"), the contact force
 * is evaluated at every RK4 stage from the state there and the linear input
 * z_rail(t') = z_rail + (t' - t) dz_rail/dt over [t, t + h], with the first derivative set by
 * fmi2SetRealInputDerivatives (order 1; 0, i.e. the input held, when none was set for the step);
 * the derivative is used for the next step only.
 *
 * Start (integer parameter start_static): 0 = from rest with all heights 0 (the paper's sudden
 * load); 1 = static equilibrium on the rail height set before fmi2ExitInitializationMode.
 * State save (fmi2Get/SetFMUstate, serialisation) copies the state.  Errors (bad parameters,
 * non-finite inputs, calls in the wrong state) return fmi2Error with a logged message.
 */
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

/* -- the FMI 2.0 types (standard, platform "default"), written out: no header needed -------- */
typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated } fmi2StatusKind;
typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
typedef void *(*fmi2CallbackAllocateMemory)(size_t, size_t);
typedef void (*fmi2CallbackFreeMemory)(void *);
typedef void (*fmi2StepFinished)(fmi2ComponentEnvironment, fmi2Status);
typedef struct {
    const fmi2CallbackLogger logger;
    const fmi2CallbackAllocateMemory allocateMemory;
    const fmi2CallbackFreeMemory freeMemory;
    const fmi2StepFinished stepFinished;
    const fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;
#define EXPORT __attribute__((visibility("default")))

#ifndef RAIL_SCALE /* metres per unit of z_rail: 1 (m), or 1e-3 for a build that takes it in mm */
#define RAIL_SCALE 1.0
#endif
#ifndef GUID
#define GUID "{8c4e810f-3df3-4a00-8276-176fa3c9f000}"
#endif

/* value references (see the modelDescription written by tests/vehicle_fmu_support.py) */
enum { M_WHEEL, M_BOGIE, M_BODY, K_PRIMARY, K_SECONDARY, C_PRIMARY, C_SECONDARY, C_HERTZ, G_ACC, N_PARAMS };
enum { VR_Z_RAIL = 10, VR_F_RAIL = 11, VR_Z_WHEEL = 12, VR_Z_BOGIE = 13, VR_Z_BODY = 14, VR_START_STATIC = 20 };
#define MAX_SUBSTEP 1e-4 /* [s] RK4 sub-step: the fastest mode (wheel on the Hertz spring, ~1.2e3 rad/s) x 1e-4 = 0.12 */

typedef enum { INSTANTIATED, INITIALISING, STEPPING, TERMINATED, FAILED } Phase;

typedef struct { /* everything a state save copies */
    double p[N_PARAMS];
    int start_static;
    double z_rail;     /* input [m], up positive */
    double z_rail_held; /* the input the last step held (the start value before the first step) */
    double dz_rail;    /* HONOUR_DERIVATIVES: dz_rail/dt over the next step [m/s] (0: held) */
    double z[3], v[3]; /* heights [m] and velocities [m/s] of wheel, bogie, body, up positive */
    double time;
    Phase phase;
} State;

typedef struct {
    State s;
    char name[128];
    const fmi2CallbackFunctions *cb;
    int logging;
} Model;

static const double DEFAULTS[N_PARAMS] = {1125.0, 2000.0, 6875.0, 6.3e6, 390e3, 23e3, 20e3, 98.92e9, 9.81};
static const char *PARAM_NAMES[N_PARAMS] = {"m_wheel", "m_bogie", "m_body", "k_primary", "k_secondary",
                                            "c_primary", "c_secondary", "C_H", "g"};

static fmi2Status fail(Model *m, fmi2Status status, const char *message) {
    if (m->cb && m->cb->logger)
        m->cb->logger(m->cb->componentEnvironment, m->name, status, "logStatusError", message);
    if (status >= fmi2Error) m->s.phase = FAILED;
    return status;
}

static double weight(const State *s) { return (s->p[M_WHEEL] + s->p[M_BOGIE] + s->p[M_BODY]) * s->p[G_ACC]; }

static double contact(const State *s, double z_wheel) { /* upward force on the wheel [N] */
#ifdef NO_FEEDTHROUGH
    double xi = (s->phase == STEPPING ? s->z_rail_held : s->z_rail) - z_wheel;
#else
    double xi = s->z_rail - z_wheel;
#endif
    return xi > 0.0 ? s->p[C_HERTZ] * xi * sqrt(xi) : 0.0;
}

static void rest_or_static(State *s) { /* the start state for the current input */
    double z0 = s->start_static ? s->z_rail - cbrt(pow(weight(s) / s->p[C_HERTZ], 2.0)) : 0.0;
    for (int i = 0; i < 3; ++i) { s->z[i] = s->start_static ? z0 : 0.0; s->v[i] = 0.0; }
}

static void accelerations(const State *s, const double *z, const double *v, double Fc, double *a) {
    const double *p = s->p;
    double f1 = p[K_PRIMARY] * (z[0] - z[1]) + p[C_PRIMARY] * (v[0] - v[1]);
    double f2 = p[K_SECONDARY] * (z[1] - z[2]) + p[C_SECONDARY] * (v[1] - v[2]);
    a[0] = (Fc - weight(s) - f1) / p[M_WHEEL];
    a[1] = (f1 - f2) / p[M_BOGIE];
    a[2] = f2 / p[M_BODY];
}

/* One RK4 step of the masses from t0 (relative to the communication point): the contact force held
 * at Fc, or, HONOUR_DERIVATIVES, evaluated at each stage on the linear rail input. */
static void rk4(State *s, double Fc, double t0, double dt) {
    double z[3], v[3], kz[4][3], kv[4][3];
    const double c[4] = {0.0, 0.5, 0.5, 1.0};
    (void)t0;
    for (int st = 0; st < 4; ++st) {
        for (int i = 0; i < 3; ++i) {
            z[i] = s->z[i] + (st ? c[st] * dt * kz[st - 1][i] : 0.0);
            v[i] = s->v[i] + (st ? c[st] * dt * kv[st - 1][i] : 0.0);
            kz[st][i] = v[i];
        }
#ifdef HONOUR_DERIVATIVES
        double xi = s->z_rail + (t0 + c[st] * dt) * s->dz_rail - z[0];
        Fc = xi > 0.0 ? s->p[C_HERTZ] * xi * sqrt(xi) : 0.0;
#endif
        accelerations(s, z, v, Fc, kv[st]);
    }
    for (int i = 0; i < 3; ++i) {
        s->z[i] += dt / 6.0 * (kz[0][i] + 2.0 * kz[1][i] + 2.0 * kz[2][i] + kz[3][i]);
        s->v[i] += dt / 6.0 * (kv[0][i] + 2.0 * kv[1][i] + 2.0 * kv[2][i] + kv[3][i]);
    }
}

static const char *invalid_parameter(const State *s) {
    static char text[160];
    for (int i = 0; i < N_PARAMS; ++i) {
        int damper = i == C_PRIMARY || i == C_SECONDARY;
        if (!isfinite(s->p[i]) || s->p[i] < 0.0 || (!damper && s->p[i] == 0.0)) {
            snprintf(text, sizeof text, "invalid parameter %s = %g (must be finite and %s)", PARAM_NAMES[i],
                     s->p[i], damper ? ">= 0" : "> 0");
            return text;
        }
    }
    if (s->start_static != 0 && s->start_static != 1) return "invalid parameter start_static (must be 0 or 1)";
    return NULL;
}

/* -- FMI 2.0 ----------------------------------------------------------------------------- */
EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

EXPORT fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                                     const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    (void)resources; (void)visible;
    if (!cb || !cb->allocateMemory || type != fmi2CoSimulation || !guid || strcmp(guid, GUID) != 0) return NULL;
    Model *m = cb->allocateMemory(1, sizeof(Model));
    if (!m) return NULL;
    memcpy(m->s.p, DEFAULTS, sizeof DEFAULTS);
    snprintf(m->name, sizeof m->name, "%s", name ? name : "chain_vehicle");
    m->cb = cb;
    m->logging = logging;
    m->s.phase = INSTANTIATED;
    return m;
}

EXPORT void fmi2FreeInstance(fmi2Component c) {
    Model *m = c;
    if (m) m->cb->freeMemory(m);
}

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    (void)n; (void)cats;
    ((Model *)c)->logging = on;
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol, fmi2Real t0,
                                      fmi2Boolean stopDefined, fmi2Real stop) {
    (void)tolDefined; (void)tol; (void)stopDefined; (void)stop;
    Model *m = c;
    if (m->s.phase != INSTANTIATED) return fail(m, fmi2Error, "fmi2SetupExperiment: not after instantiation");
    m->s.time = t0;
    return fmi2OK;
}

EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Model *m = c;
    if (m->s.phase != INSTANTIATED) return fail(m, fmi2Error, "fmi2EnterInitializationMode: wrong state");
    m->s.phase = INITIALISING;
    return fmi2OK;
}

EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Model *m = c;
    if (m->s.phase != INITIALISING) return fail(m, fmi2Error, "fmi2ExitInitializationMode: not initialising");
    const char *why = invalid_parameter(&m->s);
    if (why) return fail(m, fmi2Error, why);
    rest_or_static(&m->s);
    m->s.z_rail_held = m->s.z_rail;
    m->s.phase = STEPPING;
    return fmi2OK;
}

EXPORT fmi2Status fmi2Terminate(fmi2Component c) { ((Model *)c)->s.phase = TERMINATED; return fmi2OK; }

EXPORT fmi2Status fmi2Reset(fmi2Component c) {
    Model *m = c;
    memset(&m->s, 0, sizeof m->s);
    memcpy(m->s.p, DEFAULTS, sizeof DEFAULTS);
    m->s.phase = INSTANTIATED;
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    Model *m = c;
    State *s = &m->s;
    if (s->phase == INITIALISING) {
        if (invalid_parameter(s)) return fail(m, fmi2Error, invalid_parameter(s));
        rest_or_static(s); /* outputs during initialisation follow the inputs and parameters set */
    }
    for (size_t i = 0; i < n; ++i) {
        if (vr[i] < N_PARAMS) value[i] = s->p[vr[i]];
        else if (vr[i] == VR_Z_RAIL) value[i] = s->z_rail / RAIL_SCALE;
        else if (vr[i] == VR_F_RAIL) value[i] = -contact(s, s->z[0]) / 1000.0;
        else if (vr[i] >= VR_Z_WHEEL && vr[i] <= VR_Z_BODY) value[i] = s->z[vr[i] - VR_Z_WHEEL];
        else return fail(m, fmi2Error, "fmi2GetReal: unknown value reference");
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    Model *m = c;
    for (size_t i = 0; i < n; ++i) {
        if (!isfinite(value[i])) return fail(m, fmi2Error, "fmi2SetReal: the value is not finite");
        if (vr[i] == VR_Z_RAIL) m->s.z_rail = value[i] * RAIL_SCALE;
        else if (vr[i] < N_PARAMS && (m->s.phase == INSTANTIATED || m->s.phase == INITIALISING)) m->s.p[vr[i]] = value[i];
        else return fail(m, fmi2Error, "fmi2SetReal: not an input, or a parameter after initialisation");
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer value[]) {
    Model *m = c;
    for (size_t i = 0; i < n; ++i) {
        if (vr[i] != VR_START_STATIC) return fail(m, fmi2Error, "fmi2GetInteger: unknown value reference");
        value[i] = m->s.start_static;
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer value[]) {
    Model *m = c;
    for (size_t i = 0; i < n; ++i) {
        if (vr[i] != VR_START_STATIC || m->s.phase > INITIALISING)
            return fail(m, fmi2Error, "fmi2SetInteger: unknown value reference, or after initialisation");
        m->s.start_static = value[i];
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean value[]) {
    (void)vr; (void)value;
    return n ? fail(c, fmi2Error, "fmi2GetBoolean: no Boolean variables") : fmi2OK;
}
EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean value[]) {
    (void)vr; (void)value;
    return n ? fail(c, fmi2Error, "fmi2SetBoolean: no Boolean variables") : fmi2OK;
}
EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String value[]) {
    (void)vr; (void)value;
    return n ? fail(c, fmi2Error, "fmi2GetString: no String variables") : fmi2OK;
}
EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String value[]) {
    (void)vr; (void)value;
    return n ? fail(c, fmi2Error, "fmi2SetString: no String variables") : fmi2OK;
}

EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    (void)noSetPrior;
    Model *m = c;
    State *s = &m->s;
    if (s->phase != STEPPING) return fail(m, fmi2Error, "fmi2DoStep: not initialised, or failed");
    if (!(isfinite(h) && h > 0.0)) return fail(m, fmi2Error, "fmi2DoStep: the step size must be > 0");
    s->z_rail_held = s->z_rail;
    double Fc = contact(s, s->z[0]); /* held over the step: from the state at t and the input just set */
    int n = (int)ceil(h / MAX_SUBSTEP - 1e-9);
    for (int k = 0; k < n; ++k) rk4(s, Fc, k * (h / n), h / n);
    s->dz_rail = 0.0; /* a derivative applies to the step it was set for */
    s->time = t + h;
    for (int i = 0; i < 3; ++i)
        if (!isfinite(s->z[i]) || !isfinite(s->v[i])) return fail(m, fmi2Error, "fmi2DoStep: the state is not finite");
    return fmi2OK;
}

EXPORT fmi2Status fmi2CancelStep(fmi2Component c) { return fail(c, fmi2Error, "fmi2CancelStep: not supported"); }

/* -- state ------------------------------------------------------------------------------- */
EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    Model *m = c;
    State *copy = *state ? *state : m->cb->allocateMemory(1, sizeof(State));
    if (!copy) return fail(m, fmi2Error, "fmi2GetFMUstate: out of memory");
    *copy = m->s;
    *state = copy;
    return fmi2OK;
}
EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    if (!state) return fail(c, fmi2Error, "fmi2SetFMUstate: no state");
    ((Model *)c)->s = *(State *)state;
    return fmi2OK;
}
EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    Model *m = c;
    if (state && *state) { m->cb->freeMemory(*state); *state = NULL; }
    return fmi2OK;
}
EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    (void)c; (void)state;
    *size = sizeof(State);
    return fmi2OK;
}
EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte out[], size_t size) {
    if (size < sizeof(State)) return fail(c, fmi2Error, "fmi2SerializeFMUstate: buffer too small");
    memcpy(out, state, sizeof(State));
    return fmi2OK;
}
EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte in[], size_t size, fmi2FMUstate *state) {
    Model *m = c;
    if (size != sizeof(State)) return fail(m, fmi2Error, "fmi2DeSerializeFMUstate: wrong size");
    if (!*state) *state = m->cb->allocateMemory(1, sizeof(State));
    if (!*state) return fail(m, fmi2Error, "fmi2DeSerializeFMUstate: out of memory");
    memcpy(*state, in, sizeof(State));
    return fmi2OK;
}

/* -- what it does not provide ------------------------------------------------------------ */
EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                               const fmi2ValueReference z[], size_t nz, const fmi2Real dv[],
                                               fmi2Real dz[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz;
    return fail(c, fmi2Error, "fmi2GetDirectionalDerivative: not provided");
}
EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                              const fmi2Integer order[], const fmi2Real value[]) {
#ifdef HONOUR_DERIVATIVES
    Model *m = c;
    for (size_t i = 0; i < n; ++i) {
        if (vr[i] != VR_Z_RAIL || order[i] != 1 || !isfinite(value[i]))
            return fail(m, fmi2Error, "fmi2SetRealInputDerivatives: only the first derivative of z_rail, finite");
        m->s.dz_rail = value[i] * RAIL_SCALE;
    }
    return fmi2OK;
#else
    (void)vr; (void)n; (void)order; (void)value;
    return fail(c, fmi2Error, "fmi2SetRealInputDerivatives: the input is held over a step (canInterpolateInputs=false)");
#endif
}
EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                               const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)n; (void)order; (void)value;
    return fail(c, fmi2Error, "fmi2GetRealOutputDerivatives: not provided");
}
EXPORT fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) {
    (void)k; (void)v;
    return fail(c, fmi2Discard, "fmi2GetStatus: no asynchronous steps");
}
EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {
    Model *m = c;
    if (k == fmi2LastSuccessfulTime) { *v = m->s.time; return fmi2OK; }
    return fail(m, fmi2Discard, "fmi2GetRealStatus: only fmi2LastSuccessfulTime");
}
EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) {
    (void)k; (void)v;
    return fail(c, fmi2Discard, "fmi2GetIntegerStatus: none");
}
EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) {
    (void)k; (void)v;
    return fail(c, fmi2Discard, "fmi2GetBooleanStatus: none");
}
EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) {
    (void)k; (void)v;
    return fail(c, fmi2Discard, "fmi2GetStringStatus: none");
}
