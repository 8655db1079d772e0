/*
 * wheel_chains3.c: a vehicle FMU in plain C, FMI 3.0 co-simulation, independent of wheelrail
 * (only its own fmi3_api.h): "their" FMI 3.0 vehicle for tests/test_fmi3_vehicle.py.
 *
 * Model: N_WHEELS (compile-time; the structural parameter n_wheels) independent chains of three
 * masses (wheel, bogie, body; springs k_primary, k_secondary; dashpots c_primary, c_secondary),
 * each on its own Hertz contact F_c = C_H max(0, h_rail - h_wheel)^1.5 (the upward force on its
 * wheel); the chain's whole weight (m_wheel + m_bogie + m_body) g acts at its wheel.
 *
 * Conventions, deliberately not wheelrail's: heights, UPWARD positive; the input rail_height[i]
 * is the height of the rail surface under wheel i [m]; the output wheel_force[i] is the force of
 * wheel i on the rail, upward positive, in kN (-F_c / 1000).  Every per-wheel variable is an
 * array of n_wheels elements.
 *
 * Scheme: the input set before fmi3DoStep(t, h) is held over the step (standard semantics) and
 * so is each contact force, computed at t from the state and that input; the masses advance by
 * classical RK4 in sub-steps of at most 1e-4 s.  Between steps the force follows the input just
 * set (wheel_force depends directly on rail_height, declared).  start_static (Boolean): false
 * from rest (heights 0), true static equilibrium on the rail height set before
 * fmi3ExitInitializationMode.  State save and serialisation copy the state; bad parameters,
 * non-finite inputs and calls out of order give fmi3Error with a logged message, a step whose
 * state would not be finite fmi3Discard (the step not taken).
 *
 * Built with -DINTERMEDIATE_UPDATE (its modelDescription then declares providesIntermediateUpdate
 * and rail_height intermediateUpdate="true"), each contact force is evaluated at every RK4 stage
 * from the state there, and the rail heights over each sub-step [t_k, t_k + dt] are their values at
 * the sub-step's midpoint, asked for through the importer's fmi3IntermediateUpdateCallback
 * (intermediateVariableSetRequested at t_k + dt/2; midpoint sampling, second order in dt for an
 * input the importer knows over the step); after each sub-step it calls the callback again,
 * intermediateStepFinished, without a set request.  Without a callback (or with rail_height not
 * among the required intermediate variables) the input set before fmi3DoStep is held over the
 * step, the contact still evaluated at every stage.  Setting rail_height during an intermediate
 * update that did not request it, or any other variable there, is fmi3Error; so is any get (no
 * intermediate outputs).  The local variables intermediate_requests and intermediate_sets count,
 * over the instance's life, the callbacks that requested a set and the fmi3SetFloat64 calls that
 * answered one.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <stdlib.h>

#include "fmi3_api.h"

#ifndef N_WHEELS
#define N_WHEELS 1
#endif
#ifndef TOKEN
#define TOKEN "{5d0c7a3e-2b61-4f0e-9a57-3c1e0f3a0b71}"
#endif
#define MAX_SUBSTEP 1e-4 /* [s]: the fastest mode (wheel on the Hertz spring, ~1.2e3 rad/s) x 1e-4 = 0.12 */

enum { M_WHEEL, M_BOGIE, M_BODY, K_PRIMARY, K_SECONDARY, C_PRIMARY, C_SECONDARY, C_HERTZ, G_ACC, N_PARAMS };
/* value references (the modelDescription is written by tests/fmi3_vehicle_support.py) */
enum { VR_TIME = 0, VR_PARAM0 = 1, VR_N_WHEELS = 10, VR_START_STATIC = 11, VR_A = 12, VR_RAIL = 20, VR_FORCE = 21,
       VR_WHEEL = 22, VR_BOGIE = 23, VR_BODY = 24 };
#ifdef INTERMEDIATE_UPDATE
enum { VR_REQUESTS = 13, VR_SETS = 14 }; /* the counters (local Float64) */
#endif

typedef enum { INSTANTIATED, INITIALISING, STEPPING, TERMINATED, FAILED } Phase;

typedef struct { /* everything a state save copies */
    double p[N_PARAMS];
    double a[N_WHEELS]; /* how far each wheel trails the first [m] (declared, not used: independent chains) */
    bool start_static;
    double rail[N_WHEELS];        /* input [m], up positive */
    double z[N_WHEELS][3], v[N_WHEELS][3]; /* heights [m] and velocities [m/s]: wheel, bogie, body */
    double time;
    Phase phase;
} State;

typedef struct {
    State s;
    char name[128];
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
#ifdef INTERMEDIATE_UPDATE
    fmi3IntermediateUpdateCallback update; /* NULL: the input held over the step */
    bool in_update, set_requested;         /* inside the callback; and whether it asked for a set */
    double requests, sets;                 /* counters over the instance's life (not in the state) */
#endif
} Model;

static const double DEFAULTS[N_PARAMS] = {1125.0, 2000.0, 6875.0, 6.3e6, 390e3, 23e3, 20e3, 98.92e9, 9.81};
static const char *PARAM_NAMES[N_PARAMS] = {"m_wheel", "m_bogie", "m_body", "k_primary", "k_secondary",
                                            "c_primary", "c_secondary", "C_H", "g"};

static fmi3Status fail(Model *m, fmi3Status status, const char *message) {
    if (m->log) m->log(m->env, status, "logStatusError", message);
    if (status >= fmi3Error) m->s.phase = FAILED;
    return status;
}

static void defaults(State *s) {
    memcpy(s->p, DEFAULTS, sizeof DEFAULTS);
    for (int w = 0; w < N_WHEELS; ++w) s->a[w] = 2.5 * w; /* the start values in the modelDescription */
}

static double weight(const State *s) { return (s->p[M_WHEEL] + s->p[M_BOGIE] + s->p[M_BODY]) * s->p[G_ACC]; }

static double contact(const State *s, int w) { /* upward force on wheel w [N] */
    double xi = s->rail[w] - s->z[w][0];
    return xi > 0.0 ? s->p[C_HERTZ] * xi * sqrt(xi) : 0.0;
}

static void start_state(State *s) {
    for (int w = 0; w < N_WHEELS; ++w) {
        double z0 = s->start_static ? s->rail[w] - cbrt(pow(weight(s) / s->p[C_HERTZ], 2.0)) : 0.0;
        for (int i = 0; i < 3; ++i) { s->z[w][i] = z0; s->v[w][i] = 0.0; }
    }
}

static void accelerations(const State *s, const double z[3], const double v[3], double Fc, double a[3]) {
    const double *p = s->p;
    double f1 = p[K_PRIMARY] * (z[0] - z[1]) + p[C_PRIMARY] * (v[0] - v[1]);
    double f2 = p[K_SECONDARY] * (z[1] - z[2]) + p[C_SECONDARY] * (v[1] - v[2]);
    a[0] = (Fc - weight(s) - f1) / p[M_WHEEL];
    a[1] = (f1 - f2) / p[M_BOGIE];
    a[2] = f2 / p[M_BODY];
}

/* one RK4 step of chain w's masses z0, v0 over dt: the contact force Fc held, or,
 * INTERMEDIATE_UPDATE, evaluated at every stage on the rail height s->rail[w] */
static void rk4(const State *s, int w, double z0[3], double v0[3], double Fc, double dt) {
    double z[3], v[3], kz[4][3], kv[4][3];
    (void)w;
    const double c[4] = {0.0, 0.5, 0.5, 1.0};
    for (int st = 0; st < 4; ++st) {
        for (int i = 0; i < 3; ++i) {
            z[i] = z0[i] + (st ? c[st] * dt * kz[st - 1][i] : 0.0);
            v[i] = v0[i] + (st ? c[st] * dt * kv[st - 1][i] : 0.0);
            kz[st][i] = v[i];
        }
#ifdef INTERMEDIATE_UPDATE
        double xi = s->rail[w] - z[0];
        Fc = xi > 0.0 ? s->p[C_HERTZ] * xi * sqrt(xi) : 0.0;
#endif
        accelerations(s, z, v, Fc, kv[st]);
    }
    for (int i = 0; i < 3; ++i) {
        z0[i] += dt / 6.0 * (kz[0][i] + 2.0 * kz[1][i] + 2.0 * kz[2][i] + kz[3][i]);
        v0[i] += dt / 6.0 * (kv[0][i] + 2.0 * kv[1][i] + 2.0 * kv[2][i] + kv[3][i]);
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
    return NULL;
}

/* -- life cycle ---------------------------------------------------------------------------- */
FMI3_EXPORT const char *fmi3GetVersion(void) { return "3.0"; }

FMI3_EXPORT fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n, const fmi3String cats[]) {
    (void)c; (void)on; (void)n; (void)cats;
    return fmi3OK;
}

FMI3_EXPORT fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String resources,
                                                     fmi3Boolean visible, fmi3Boolean logging, fmi3Boolean eventMode,
                                                     fmi3Boolean earlyReturn, const fmi3ValueReference required[],
                                                     size_t nRequired, fmi3InstanceEnvironment env,
                                                     fmi3LogMessageCallback log, fmi3IntermediateUpdateCallback upd) {
    (void)resources; (void)visible; (void)logging; (void)required; (void)nRequired; (void)upd;
#ifdef INTERMEDIATE_UPDATE
    bool rail_required = false; /* the importer may set only the variables it required */
    for (size_t i = 0; i < nRequired; ++i) rail_required = rail_required || required[i] == VR_RAIL;
#endif
    if (!token || strcmp(token, TOKEN) != 0) {
        if (log) log(env, fmi3Error, "logStatusError", "fmi3InstantiateCoSimulation: wrong instantiation token");
        return NULL;
    }
    if (eventMode || earlyReturn) {
        if (log) log(env, fmi3Error, "logStatusError", "fmi3InstantiateCoSimulation: no event mode, no early return");
        return NULL;
    }
    Model *m = calloc(1, sizeof(Model));
    if (!m) return NULL;
    defaults(&m->s);
    snprintf(m->name, sizeof m->name, "%s", name ? name : "wheel_chains3");
    m->env = env;
    m->log = log;
#ifdef INTERMEDIATE_UPDATE
    m->update = rail_required ? upd : NULL;
#endif
    m->s.phase = INSTANTIATED;
    return m;
}

FMI3_EXPORT void fmi3FreeInstance(fmi3Instance c) { free(c); }

FMI3_EXPORT fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean tolDefined, fmi3Float64 tol,
                                                   fmi3Float64 t0, fmi3Boolean stopDefined, fmi3Float64 stop) {
    (void)tolDefined; (void)tol; (void)stopDefined; (void)stop;
    Model *m = c;
    if (m->s.phase != INSTANTIATED) return fail(m, fmi3Error, "fmi3EnterInitializationMode: wrong state");
    m->s.time = t0;
    m->s.phase = INITIALISING;
    return fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
    Model *m = c;
    if (m->s.phase != INITIALISING) return fail(m, fmi3Error, "fmi3ExitInitializationMode: not initialising");
    const char *why = invalid_parameter(&m->s);
    if (why) return fail(m, fmi3Error, why);
    start_state(&m->s);
    m->s.phase = STEPPING; /* Step Mode */
    return fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3Terminate(fmi3Instance c) {
    Model *m = c;
    if (m->s.phase != STEPPING && m->s.phase != FAILED) return fail(m, fmi3Error, "fmi3Terminate: not stepping");
    m->s.phase = TERMINATED;
    return fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3Reset(fmi3Instance c) {
    Model *m = c;
    memset(&m->s, 0, sizeof m->s);
    defaults(&m->s);
    m->s.phase = INSTANTIATED;
    return fmi3OK;
}

/* -- values -------------------------------------------------------------------------------- */
static size_t count(fmi3ValueReference vr) { return vr >= VR_RAIL || vr == VR_A ? N_WHEELS : 1; }

FMI3_EXPORT fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 value[],
                                      size_t nValues) {
    Model *m = c;
    State *s = &m->s;
#ifdef INTERMEDIATE_UPDATE
    if (m->in_update) return fail(m, fmi3Error, "fmi3GetFloat64: no intermediate outputs (intermediateVariableGetAllowed)");
#endif
    if (s->phase == INITIALISING) {
        if (invalid_parameter(s)) return fail(m, fmi3Error, invalid_parameter(s));
        start_state(s); /* outputs during initialisation follow the inputs and parameters set */
    }
    size_t k = 0;
    for (size_t i = 0; i < nvr; ++i) {
        if (k + count(vr[i]) > nValues) return fail(m, fmi3Error, "fmi3GetFloat64: nValues too small");
        if (vr[i] == VR_TIME) value[k++] = s->time;
        else if (vr[i] >= VR_PARAM0 && vr[i] < VR_PARAM0 + N_PARAMS) value[k++] = s->p[vr[i] - VR_PARAM0];
        else if (vr[i] == VR_A) for (int w = 0; w < N_WHEELS; ++w) value[k++] = s->a[w];
#ifdef INTERMEDIATE_UPDATE
        else if (vr[i] == VR_REQUESTS || vr[i] == VR_SETS) value[k++] = vr[i] == VR_REQUESTS ? m->requests : m->sets;
#endif
        else if (vr[i] >= VR_RAIL && vr[i] <= VR_BODY) {
            for (int w = 0; w < N_WHEELS; ++w)
                value[k++] = vr[i] == VR_RAIL ? s->rail[w] : vr[i] == VR_FORCE ? -contact(s, w) / 1000.0
                                                                               : s->z[w][vr[i] - VR_WHEEL];
        } else return fail(m, fmi3Error, "fmi3GetFloat64: not a Float64 variable");
    }
    if (k != nValues) return fail(m, fmi3Error, "fmi3GetFloat64: nValues does not match the variables");
    return fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                      const fmi3Float64 value[], size_t nValues) {
    Model *m = c;
    size_t k = 0;
#ifdef INTERMEDIATE_UPDATE
    if (m->in_update) {
        if (!m->set_requested) return fail(m, fmi3Error, "fmi3SetFloat64: rail_height set in an intermediate update "
                                                         "that did not request it");
        for (size_t i = 0; i < nvr; ++i)
            if (vr[i] != VR_RAIL)
                return fail(m, fmi3Error, "fmi3SetFloat64: only rail_height can be set in an intermediate update");
    }
#endif
    for (size_t i = 0; i < nvr; ++i) {
        if (k + count(vr[i]) > nValues) return fail(m, fmi3Error, "fmi3SetFloat64: nValues too small");
        for (size_t j = 0; j < count(vr[i]); ++j)
            if (!isfinite(value[k + j])) return fail(m, fmi3Error, "fmi3SetFloat64: the value is not finite");
        if (vr[i] == VR_RAIL) {
            memcpy(m->s.rail, value + k, sizeof m->s.rail);
            k += N_WHEELS;
        } else if (vr[i] == VR_A && (m->s.phase == INSTANTIATED || m->s.phase == INITIALISING)) {
            memcpy(m->s.a, value + k, sizeof m->s.a);
            k += N_WHEELS;
        } else if (vr[i] >= VR_PARAM0 && vr[i] < VR_PARAM0 + N_PARAMS &&
                   (m->s.phase == INSTANTIATED || m->s.phase == INITIALISING)) {
            m->s.p[vr[i] - VR_PARAM0] = value[k++];
        } else return fail(m, fmi3Error, "fmi3SetFloat64: not an input, or a parameter after initialisation");
    }
    if (k != nValues) return fail(m, fmi3Error, "fmi3SetFloat64: nValues does not match the variables");
#ifdef INTERMEDIATE_UPDATE
    if (m->in_update) m->sets += 1;
#endif
    return fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3GetUInt64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3UInt64 value[],
                                     size_t nValues) {
    if (nvr != nValues) return fail(c, fmi3Error, "fmi3GetUInt64: nValues does not match");
    for (size_t i = 0; i < nvr; ++i) {
        if (vr[i] != VR_N_WHEELS) return fail(c, fmi3Error, "fmi3GetUInt64: not a UInt64 variable");
        value[i] = N_WHEELS;
    }
    return fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3SetUInt64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                     const fmi3UInt64 value[], size_t nValues) {
    if (nvr != nValues) return fail(c, fmi3Error, "fmi3SetUInt64: nValues does not match");
    for (size_t i = 0; i < nvr; ++i)
        if (vr[i] != VR_N_WHEELS || value[i] != N_WHEELS)
            return fail(c, fmi3Error, "fmi3SetUInt64: n_wheels is fixed by the build");
    return fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3GetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Boolean value[],
                                      size_t nValues) {
    Model *m = c;
    if (nvr != nValues) return fail(m, fmi3Error, "fmi3GetBoolean: nValues does not match");
    for (size_t i = 0; i < nvr; ++i) {
        if (vr[i] != VR_START_STATIC) return fail(m, fmi3Error, "fmi3GetBoolean: not a Boolean variable");
        value[i] = m->s.start_static;
    }
    return fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3SetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                      const fmi3Boolean value[], size_t nValues) {
    Model *m = c;
    if (nvr != nValues) return fail(m, fmi3Error, "fmi3SetBoolean: nValues does not match");
    for (size_t i = 0; i < nvr; ++i) {
        if (vr[i] != VR_START_STATIC || m->s.phase > INITIALISING)
            return fail(m, fmi3Error, "fmi3SetBoolean: not a Boolean parameter, or after initialisation");
        m->s.start_static = value[i];
    }
    return fmi3OK;
}

/* the types it has no variables of */
#define NO_VARIABLES(T, CT)                                                                                       \
    FMI3_EXPORT fmi3Status fmi3Get##T(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, CT value[],      \
                                      size_t nValues) {                                                           \
        (void)vr; (void)value; (void)nValues;                                                                     \
        return nvr ? fail(c, fmi3Error, "fmi3Get" #T ": no variables of this type") : fmi3OK;                     \
    }                                                                                                             \
    FMI3_EXPORT fmi3Status fmi3Set##T(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const CT value[], \
                                      size_t nValues) {                                                           \
        (void)vr; (void)value; (void)nValues;                                                                     \
        return nvr ? fail(c, fmi3Error, "fmi3Set" #T ": no variables of this type") : fmi3OK;                     \
    }
NO_VARIABLES(Float32, fmi3Float32)
NO_VARIABLES(Int8, fmi3Int8)
NO_VARIABLES(UInt8, fmi3UInt8)
NO_VARIABLES(Int16, fmi3Int16)
NO_VARIABLES(UInt16, fmi3UInt16)
NO_VARIABLES(Int32, fmi3Int32)
NO_VARIABLES(UInt32, fmi3UInt32)
NO_VARIABLES(Int64, fmi3Int64)
NO_VARIABLES(String, fmi3String)

/* -- stepping ------------------------------------------------------------------------------ */
#ifdef INTERMEDIATE_UPDATE
/* The importer's callback at time t (set: it may set rail_height there); 0 if it failed the FMU
 * (an fmi3SetFloat64 refused inside it). */
static int intermediate_update(Model *m, double t, bool set, bool finished) {
    fmi3Boolean early = false;
    fmi3Float64 early_time = t;
    m->in_update = true;
    m->set_requested = set;
    if (set) m->requests += 1;
    m->update(m->env, t, set, false, finished, false, &early, &early_time);
    m->in_update = m->set_requested = false;
    return m->s.phase != FAILED;
}

/* All chains over [t, t + h] in n sub-steps: the rail heights at each sub-step's midpoint from the
 * callback (held without one), the contact at every RK4 stage. */
static fmi3Status sub_steps(Model *m, double t, double h, int n) {
    State *s = &m->s;
    double dt = h / n;
    for (int k = 0; k < n; ++k) {
        double t0 = t + k * dt;
        if (m->update && !intermediate_update(m, t0 + 0.5 * dt, true, false))
            return fmi3Error; /* its message logged by the refused set */
        for (int w = 0; w < N_WHEELS; ++w) rk4(s, w, s->z[w], s->v[w], 0.0, dt);
        if (m->update && !intermediate_update(m, k + 1 == n ? t + h : t0 + dt, false, true)) return fmi3Error;
    }
    return fmi3OK;
}
#endif

FMI3_EXPORT fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noSetPrior,
                                  fmi3Boolean *eventNeeded, fmi3Boolean *terminate, fmi3Boolean *early,
                                  fmi3Float64 *lastTime) {
    (void)noSetPrior;
    Model *m = c;
    State *s = &m->s;
    *eventNeeded = *terminate = *early = false;
    *lastTime = s->time;
    if (s->phase != STEPPING) return fail(m, fmi3Error, "fmi3DoStep: not in Step Mode");
    if (!(isfinite(h) && h > 0.0)) return fail(m, fmi3Error, "fmi3DoStep: the step size must be > 0");
    int n = (int)ceil(h / MAX_SUBSTEP - 1e-9);
    State before = *s;
#ifdef INTERMEDIATE_UPDATE
    if (sub_steps(m, t, h, n) != fmi3OK) return fmi3Error;
#endif
    for (int w = 0; w < N_WHEELS; ++w) {
#ifndef INTERMEDIATE_UPDATE
        double Fc = contact(s, w); /* held over the step: from the state at t and the input just set */
        for (int k = 0; k < n; ++k) rk4(s, w, s->z[w], s->v[w], Fc, h / n);
#endif
        for (int i = 0; i < 3; ++i)
            if (!isfinite(s->z[w][i]) || !isfinite(s->v[w][i])) { /* not taken: still at t */
                *s = before;
                return fail(m, fmi3Discard, "fmi3DoStep: the state would not be finite; the step is not taken");
            }
    }
    s->time = t + h;
    *lastTime = s->time;
    return fmi3OK;
}

FMI3_EXPORT fmi3Status fmi3EnterStepMode(fmi3Instance c) {
    return fail(c, fmi3Error, "fmi3EnterStepMode: no event mode (it steps from fmi3ExitInitializationMode)");
}

/* -- state ----------------------------------------------------------------------------------- */
FMI3_EXPORT fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *state) {
    Model *m = c;
    State *copy = *state ? *state : malloc(sizeof(State));
    if (!copy) return fail(m, fmi3Error, "fmi3GetFMUState: out of memory");
    *copy = m->s;
    *state = copy;
    return fmi3OK;
}
FMI3_EXPORT fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState state) {
    if (!state) return fail(c, fmi3Error, "fmi3SetFMUState: no state");
    ((Model *)c)->s = *(State *)state;
    return fmi3OK;
}
FMI3_EXPORT fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *state) {
    (void)c;
    if (state && *state) { free(*state); *state = NULL; }
    return fmi3OK;
}
FMI3_EXPORT fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState state, size_t *size) {
    (void)c; (void)state;
    *size = sizeof(State);
    return fmi3OK;
}
FMI3_EXPORT fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState state, fmi3Byte out[], size_t size) {
    if (size < sizeof(State)) return fail(c, fmi3Error, "fmi3SerializeFMUState: buffer too small");
    memcpy(out, state, sizeof(State));
    return fmi3OK;
}
FMI3_EXPORT fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte in[], size_t size, fmi3FMUState *state) {
    Model *m = c;
    if (size != sizeof(State)) return fail(m, fmi3Error, "fmi3DeserializeFMUState: wrong size");
    if (!*state) *state = malloc(sizeof(State));
    if (!*state) return fail(m, fmi3Error, "fmi3DeserializeFMUState: out of memory");
    memcpy(*state, in, sizeof(State));
    return fmi3OK;
}

/* -- what it does not provide: fmi3Error with a message (NULL for the other interfaces) -------- */
#define NOT_PROVIDED(c, what) return fail((c), fmi3Error, what ": not provided by this FMU")

FMI3_EXPORT fmi3Instance fmi3InstantiateModelExchange(fmi3String a, fmi3String b, fmi3String d, fmi3Boolean e,
                                                      fmi3Boolean f, fmi3InstanceEnvironment g,
                                                      fmi3LogMessageCallback h) {
    (void)a; (void)b; (void)d; (void)e; (void)f; (void)g; (void)h;
    return NULL;
}
FMI3_EXPORT fmi3Instance fmi3InstantiateScheduledExecution(fmi3String a, fmi3String b, fmi3String d, fmi3Boolean e,
                                                           fmi3Boolean f, fmi3InstanceEnvironment g,
                                                           fmi3LogMessageCallback h, fmi3ClockUpdateCallback i,
                                                           fmi3LockPreemptionCallback j,
                                                           fmi3UnlockPreemptionCallback k) {
    (void)a; (void)b; (void)d; (void)e; (void)f; (void)g; (void)h; (void)i; (void)j; (void)k;
    return NULL;
}
FMI3_EXPORT fmi3Status fmi3EnterEventMode(fmi3Instance c) { NOT_PROVIDED(c, "fmi3EnterEventMode"); }
FMI3_EXPORT fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, size_t sizes[],
                                     fmi3Binary v[], size_t n) {
    (void)vr; (void)sizes; (void)v; (void)n;
    return nvr ? fail(c, fmi3Error, "fmi3GetBinary: no Binary variables") : fmi3OK;
}
FMI3_EXPORT fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const size_t sizes[],
                                     const fmi3Binary v[], size_t n) {
    (void)vr; (void)sizes; (void)v; (void)n;
    return nvr ? fail(c, fmi3Error, "fmi3SetBinary: no Binary variables") : fmi3OK;
}
FMI3_EXPORT fmi3Status fmi3GetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Clock v[]) {
    (void)vr; (void)n; (void)v;
    NOT_PROVIDED(c, "fmi3GetClock");
}
FMI3_EXPORT fmi3Status fmi3SetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Clock v[]) {
    (void)vr; (void)n; (void)v;
    NOT_PROVIDED(c, "fmi3SetClock");
}
FMI3_EXPORT fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance c, fmi3ValueReference vr, size_t *n) {
    (void)vr; (void)n;
    NOT_PROVIDED(c, "fmi3GetNumberOfVariableDependencies");
}
FMI3_EXPORT fmi3Status fmi3GetVariableDependencies(fmi3Instance c, fmi3ValueReference vr, size_t a[],
                                                   fmi3ValueReference b[], size_t d[], fmi3DependencyKind e[],
                                                   size_t n) {
    (void)vr; (void)a; (void)b; (void)d; (void)e; (void)n;
    NOT_PROVIDED(c, "fmi3GetVariableDependencies");
}
FMI3_EXPORT fmi3Status fmi3GetDirectionalDerivative(fmi3Instance c, const fmi3ValueReference a[], size_t b,
                                                    const fmi3ValueReference d[], size_t e, const fmi3Float64 f[],
                                                    size_t g, fmi3Float64 h[], size_t i) {
    (void)a; (void)b; (void)d; (void)e; (void)f; (void)g; (void)h; (void)i;
    NOT_PROVIDED(c, "fmi3GetDirectionalDerivative");
}
FMI3_EXPORT fmi3Status fmi3GetAdjointDerivative(fmi3Instance c, const fmi3ValueReference a[], size_t b,
                                                const fmi3ValueReference d[], size_t e, const fmi3Float64 f[],
                                                size_t g, fmi3Float64 h[], size_t i) {
    (void)a; (void)b; (void)d; (void)e; (void)f; (void)g; (void)h; (void)i;
    NOT_PROVIDED(c, "fmi3GetAdjointDerivative");
}
FMI3_EXPORT fmi3Status fmi3EnterConfigurationMode(fmi3Instance c) { NOT_PROVIDED(c, "fmi3EnterConfigurationMode"); }
FMI3_EXPORT fmi3Status fmi3ExitConfigurationMode(fmi3Instance c) { NOT_PROVIDED(c, "fmi3ExitConfigurationMode"); }
FMI3_EXPORT fmi3Status fmi3GetIntervalDecimal(fmi3Instance c, const fmi3ValueReference a[], size_t b, fmi3Float64 d[],
                                              fmi3IntervalQualifier e[]) {
    (void)a; (void)b; (void)d; (void)e;
    NOT_PROVIDED(c, "fmi3GetIntervalDecimal");
}
FMI3_EXPORT fmi3Status fmi3GetIntervalFraction(fmi3Instance c, const fmi3ValueReference a[], size_t b, fmi3UInt64 d[],
                                               fmi3UInt64 e[], fmi3IntervalQualifier f[]) {
    (void)a; (void)b; (void)d; (void)e; (void)f;
    NOT_PROVIDED(c, "fmi3GetIntervalFraction");
}
FMI3_EXPORT fmi3Status fmi3GetShiftDecimal(fmi3Instance c, const fmi3ValueReference a[], size_t b, fmi3Float64 d[]) {
    (void)a; (void)b; (void)d;
    NOT_PROVIDED(c, "fmi3GetShiftDecimal");
}
FMI3_EXPORT fmi3Status fmi3GetShiftFraction(fmi3Instance c, const fmi3ValueReference a[], size_t b, fmi3UInt64 d[],
                                            fmi3UInt64 e[]) {
    (void)a; (void)b; (void)d; (void)e;
    NOT_PROVIDED(c, "fmi3GetShiftFraction");
}
FMI3_EXPORT fmi3Status fmi3SetIntervalDecimal(fmi3Instance c, const fmi3ValueReference a[], size_t b,
                                              const fmi3Float64 d[]) {
    (void)a; (void)b; (void)d;
    NOT_PROVIDED(c, "fmi3SetIntervalDecimal");
}
FMI3_EXPORT fmi3Status fmi3SetIntervalFraction(fmi3Instance c, const fmi3ValueReference a[], size_t b,
                                               const fmi3UInt64 d[], const fmi3UInt64 e[]) {
    (void)a; (void)b; (void)d; (void)e;
    NOT_PROVIDED(c, "fmi3SetIntervalFraction");
}
FMI3_EXPORT fmi3Status fmi3SetShiftDecimal(fmi3Instance c, const fmi3ValueReference a[], size_t b,
                                           const fmi3Float64 d[]) {
    (void)a; (void)b; (void)d;
    NOT_PROVIDED(c, "fmi3SetShiftDecimal");
}
FMI3_EXPORT fmi3Status fmi3SetShiftFraction(fmi3Instance c, const fmi3ValueReference a[], size_t b,
                                            const fmi3UInt64 d[], const fmi3UInt64 e[]) {
    (void)a; (void)b; (void)d; (void)e;
    NOT_PROVIDED(c, "fmi3SetShiftFraction");
}
FMI3_EXPORT fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance c) { NOT_PROVIDED(c, "fmi3EvaluateDiscreteStates"); }
FMI3_EXPORT fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *a, fmi3Boolean *b, fmi3Boolean *d,
                                                fmi3Boolean *e, fmi3Boolean *f, fmi3Float64 *g) {
    (void)a; (void)b; (void)d; (void)e; (void)f; (void)g;
    NOT_PROVIDED(c, "fmi3UpdateDiscreteStates");
}
FMI3_EXPORT fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) { NOT_PROVIDED(c, "fmi3EnterContinuousTimeMode"); }
FMI3_EXPORT fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean a, fmi3Boolean *b, fmi3Boolean *d) {
    (void)a; (void)b; (void)d;
    NOT_PROVIDED(c, "fmi3CompletedIntegratorStep");
}
FMI3_EXPORT fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 t) { (void)t; NOT_PROVIDED(c, "fmi3SetTime"); }
FMI3_EXPORT fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 x[], size_t n) {
    (void)x; (void)n;
    NOT_PROVIDED(c, "fmi3SetContinuousStates");
}
FMI3_EXPORT fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 x[], size_t n) {
    (void)x; (void)n;
    NOT_PROVIDED(c, "fmi3GetContinuousStateDerivatives");
}
FMI3_EXPORT fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 x[], size_t n) {
    (void)x; (void)n;
    NOT_PROVIDED(c, "fmi3GetEventIndicators");
}
FMI3_EXPORT fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t n) {
    (void)x; (void)n;
    NOT_PROVIDED(c, "fmi3GetContinuousStates");
}
FMI3_EXPORT fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t n) {
    (void)x; (void)n;
    NOT_PROVIDED(c, "fmi3GetNominalsOfContinuousStates");
}
FMI3_EXPORT fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *n) {
    (void)n;
    NOT_PROVIDED(c, "fmi3GetNumberOfEventIndicators");
}
FMI3_EXPORT fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *n) {
    (void)n;
    NOT_PROVIDED(c, "fmi3GetNumberOfContinuousStates");
}
FMI3_EXPORT fmi3Status fmi3GetOutputDerivatives(fmi3Instance c, const fmi3ValueReference a[], size_t b,
                                                const fmi3Int32 d[], fmi3Float64 e[], size_t f) {
    (void)a; (void)b; (void)d; (void)e; (void)f;
    NOT_PROVIDED(c, "fmi3GetOutputDerivatives");
}
FMI3_EXPORT fmi3Status fmi3ActivateModelPartition(fmi3Instance c, fmi3ValueReference a, fmi3Float64 b) {
    (void)a; (void)b;
    NOT_PROVIDED(c, "fmi3ActivateModelPartition");
}
