/*
 * The FMI 3.0 co-simulation layer of wheelrail's standalone FMUs: the fmi3 functions over the
 * FMI-independent core (wr_api.c, wr_state.c), the same model, semantics and statuses as the
 * FMI 2.0 layer (docs/fmus.md, "FMI 3.0").  A value reference indexes wr3_vars (wr_fmi3.h):
 * the per-contact variables are arrays whose elements are consecutive rows of wr_vars, sized
 * by the structural parameter n_contacts, which the build fixes (another value is fmi3Error:
 * rebuild).  No event mode, no intermediate update, no early return; the functions for
 * those are in wr_fmi3_other.c.  A call's references are checked once and remembered, with
 * their rows and places (wr_fmi3_memo.c).
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "wr_fmi3.h"
#include "wr_fmi3_memo.h"
#include "wr_instance.h"

#define API "fmi3"

static void emit(const Instance *in, WrStatus status, const char *category, const char *text) {
    fmi3LogMessageCallback logger = (fmi3LogMessageCallback)in->logger;
    logger(in->env, (fmi3Status)status, category, text);
}

/* -- instantiation ---------------------------------------------------------------------- */
FMI3_Export const char *fmi3GetVersion(void) { return fmi3Version; }

FMI3_Export fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible, fmi3Boolean logging,
    fmi3Boolean event_mode_used, fmi3Boolean early_return_allowed, const fmi3ValueReference required[],
    size_t n_required, fmi3InstanceEnvironment env, fmi3LogMessageCallback log, fmi3IntermediateUpdateCallback iu) {
    Instance probe, *in;
    const char *call = "fmi3InstantiateCoSimulation";
    (void)visible; (void)early_return_allowed; (void)required; (void)iu;
    memset(&probe, 0, sizeof probe);
    probe.name = (char *)(name ? name : "?");
    probe.emit = emit;
    probe.logger = (WrFunction)log;
    probe.env = env;
    probe.api = API;
    probe.resources = resources; /* FMI 3.0: a folder's path (the discrete track's ring.bin) */
    probe.logging = logging;
    if (!token || strcmp(token, wr_guid) != 0) {
        wr_say(&probe, WS_ERROR, "%s: instantiationToken %s does not match this FMU's %s", call,
               token ? token : "(null)", wr_guid);
        return NULL;
    }
    if (event_mode_used || n_required > 0) {
        wr_say(&probe, WS_ERROR, "%s: %s", call, event_mode_used ? "this FMU has no event mode (hasEventMode = false)"
                                                 : "this FMU has no intermediate variables");
        return NULL;
    }
    in = wr_instantiate(&probe, call);
    if (!in) return NULL;
    in->layer = calloc(1, sizeof(Buffers));
    if (!in->layer || !wr3_buffers(in, call, (size_t)wr_n_vars + 1)) {
        wr_say(&probe, WS_ERROR, "%s: out of memory", call);
        wr3_free_layer(in);
        wr_free_instance(in);
        return NULL;
    }
    return in;
}

FMI3_Export void fmi3FreeInstance(fmi3Instance c) {
    wr3_free_layer(c);
    wr_free_instance(c);
}

FMI3_Export fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n, const fmi3String cats[]) {
    return (fmi3Status)wr_set_debug_logging(c, "fmi3SetDebugLogging", on, n, cats);
}

/* -- life cycle ------------------------------------------------------------------------- */
FMI3_Export fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean tol_defined, fmi3Float64 tol,
                                                   fmi3Float64 start, fmi3Boolean stop_defined, fmi3Float64 stop) {
    const char *call = "fmi3EnterInitializationMode";
    WrStatus s;
    (void)tol_defined; (void)tol; (void)stop_defined; (void)stop;
    s = wr_setup_experiment(c, call, start);
    if (s == WS_ERROR) return fmi3Error;
    return (fmi3Status)(s | wr_enter_initialization(c, call)); /* OK 0 or Warning 1, then OK 0 */
}

FMI3_Export fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
    return (fmi3Status)wr_exit_initialization(c, "fmi3ExitInitializationMode");
}

FMI3_Export fmi3Status fmi3EnterConfigurationMode(fmi3Instance c) {
    Instance *in = c;
    if (!wr_phase_is(in, "fmi3EnterConfigurationMode", PH_INSTANTIATED, PH_INSTANTIATED)) return fmi3Error;
    in->head->phase = PH_CONFIG;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3ExitConfigurationMode(fmi3Instance c) {
    Instance *in = c;
    if (!wr_phase_is(in, "fmi3ExitConfigurationMode", PH_CONFIG, PH_CONFIG)) return fmi3Error;
    in->head->phase = PH_INSTANTIATED;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3Terminate(fmi3Instance c) { return (fmi3Status)wr_terminate(c, "fmi3Terminate"); }

FMI3_Export fmi3Status fmi3Reset(fmi3Instance c) {
    if (!c) return fmi3Error;
    wr_reset(c);
    return fmi3OK;
}

/* -- getters ---------------------------------------------------------------------------- */
/* The values of vr[0..n-1] (type `want`, nValues elements) as doubles into x[0..nValues-1]:
 * the rows of every reference in one call of the core (the outputs computed once; it checks
 * the phase), straight into x unless `time` is among them.  Inline, as set_numbers: each
 * fmi3Get* calls it with its own `want`. */
static inline fmi3Status get_numbers(Instance *in, const char *call, const fmi3ValueReference vr[], size_t n,
                                     double *x, size_t n_values, int want) {
    const Memo *mm;
    Buffers *b;
    size_t m = 0, at = 0;
    if (!in || !(mm = wr3_get_memo(in, call, vr, n, n_values, want))) return fmi3Error;
    if (mm->identity) return wr_get_slots(in, call, mm->slots, mm->m, x) == WS_OK ? fmi3OK : fmi3Error;
    if (!(b = wr3_buffers(in, call, n_values)) || wr_get_slots(in, call, mm->slots, mm->m, b->values) != WS_OK)
        return fmi3Error;
    for (size_t k = 0; k < n; k++) {
        const Wr3Var *v = &wr3_vars[vr[k]];
        if (v->kind == WR3_TIME) {
            x[at++] = in->head->time;
            continue;
        }
        for (int i = 0; i < v->count; i++) x[at++] = b->values[m++];
    }
    return fmi3OK;
}

/* A master's every-step call is a remembered get without `time`: its slots straight to the core
 * (get_numbers; the memo's rows were checked when it was made). */
FMI3_Export fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 v[],
                                      size_t n_values) {
    return get_numbers(c, "fmi3GetFloat64", vr, n, v, n_values, WR_REAL);
}

/* Int32 and Boolean through doubles, one element at a time. */
static fmi3Status get_ints(Instance *in, const char *call, const fmi3ValueReference vr[], size_t n,
                           fmi3Int32 *ints, fmi3Boolean *bools, size_t n_values, int want) {
    double x;
    size_t at = 0;
    if (!in || get_numbers(in, call, vr, 0, &x, 0, want) != fmi3OK) return fmi3Error; /* the phase */
    if (wr3_rows_of(in, call, vr, n, n_values, want) < 0) return fmi3Error;
    for (size_t k = 0; k < n; k++) {
        const Wr3Var *v = &wr3_vars[vr[k]];
        for (int i = 0; i < v->count; i++, at++) {
            unsigned row = (unsigned)(v->first + i);
            if (wr_get_values(in, call, &row, 1, &x, want) != WS_OK) return fmi3Error;
            if (ints) ints[at] = isfinite(x) ? (fmi3Int32)x : 0;
            else bools[at] = isfinite(x) && x != 0.0;
        }
    }
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3GetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Int32 v[],
                                    size_t n_values) {
    return get_ints(c, "fmi3GetInt32", vr, n, v, NULL, n_values, WR_INTEGER);
}

FMI3_Export fmi3Status fmi3GetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Boolean v[],
                                      size_t n_values) {
    return get_ints(c, "fmi3GetBoolean", vr, n, NULL, v, n_values, WR_BOOLEAN);
}

FMI3_Export fmi3Status fmi3GetString(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3String v[],
                                     size_t n_values) {
    Instance *in = c;
    double x;
    if (!in || get_numbers(in, "fmi3GetString", vr, 0, &x, 0, WR_STRING) != fmi3OK) return fmi3Error;
    if (wr3_rows_of(in, "fmi3GetString", vr, n, n_values, WR_STRING) < 0) return fmi3Error;
    for (size_t k = 0; k < n; k++) { /* String variables are scalars here */
        unsigned row = (unsigned)wr3_vars[vr[k]].first;
        if (wr_get_values(in, "fmi3GetString", &row, 1, &x, WR_STRING) != WS_OK) return fmi3Error;
        v[k] = wr_vars[row].choices[(int)x];
    }
    return fmi3OK;
}

/* n_contacts: readable in every state (it sizes the arrays). */
FMI3_Export fmi3Status fmi3GetUInt64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3UInt64 v[],
                                     size_t n_values) {
    Instance *in = c;
    if (!in || wr3_rows_of(in, "fmi3GetUInt64", vr, n, n_values, WR_UINT64) < 0) return fmi3Error;
    for (size_t k = 0; k < n; k++) v[k] = (fmi3UInt64)wr3_n_contacts;
    return fmi3OK;
}

/* -- setters ---------------------------------------------------------------------------- */
/* Check the references and nValues (all known, of the type, settable now: otherwise nothing
 * is set); their memo (the rows, one per element), or NULL: refused.  The rows of a memo were
 * checked against the core's table when it was made; a repeated call checks the phase only. */
static inline const Memo *set_allowed(Instance *in, const char *call, const fmi3ValueReference vr[], size_t n,
                                      size_t n_values, int want) {
    const Memo *mm;
    int hit;
    if (!in || !(mm = wr3_set_memo(in, call, vr, n, n_values, want, &hit))) return NULL;
    if (!mm->identity) {
        wr_say(in, WS_ERROR, "%s: `time` is the independent variable and cannot be set; nothing set", call);
        return NULL;
    }
    if (n > 0 && in->head->phase == PH_CONFIG) {
        wr_say(in, WS_ERROR, "%s: only the structural parameter n_contacts can be set in Configuration Mode; "
               "nothing set", call);
        return NULL;
    }
    return wr_set_allowed(in, call, mm->rows, hit ? 0 : mm->m, want) ? mm : NULL;
}

/* The memo's rows set to x, ints or bools (one per row, in order); the worst status.  Inline:
 * fmi3SetFloat64's every-step call then has x's loop alone. */
static inline fmi3Status set_rows(Instance *in, const char *call, const Memo *mm, const double *x,
                                  const fmi3Int32 *ints, const fmi3Boolean *bools, int want) {
    WrStatus worst = WS_OK;
    for (size_t i = 0; i < mm->m; i++) {
        double value = x ? x[i] : ints ? (double)ints[i] : (bools[i] ? 1.0 : 0.0);
        WrStatus s = wr_set_value(in, call, mm->rows[i], value, want);
        if (s > worst) worst = s;
    }
    return (fmi3Status)worst;
}

static inline fmi3Status set_numbers(Instance *in, const char *call, const fmi3ValueReference vr[], size_t n,
                                     const double *x, const fmi3Int32 *ints, const fmi3Boolean *bools,
                                     size_t n_values, int want) {
    const Memo *mm = set_allowed(in, call, vr, n, n_values, want);
    return mm ? set_rows(in, call, mm, x, ints, bools, want) : fmi3Error;
}

/* A master's every-step call is the last set's references again: set_allowed then checks the
 * phase only. */
FMI3_Export fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                      const fmi3Float64 v[], size_t n_values) {
    return set_numbers(c, "fmi3SetFloat64", vr, n, v, NULL, NULL, n_values, WR_REAL);
}

FMI3_Export fmi3Status fmi3SetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Int32 v[],
                                    size_t n_values) {
    return set_numbers(c, "fmi3SetInt32", vr, n, NULL, v, NULL, n_values, WR_INTEGER);
}

FMI3_Export fmi3Status fmi3SetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                      const fmi3Boolean v[], size_t n_values) {
    return set_numbers(c, "fmi3SetBoolean", vr, n, NULL, NULL, v, n_values, WR_BOOLEAN);
}

FMI3_Export fmi3Status fmi3SetString(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3String v[],
                                     size_t n_values) {
    WrStatus worst = WS_OK;
    const Memo *mm = set_allowed(c, "fmi3SetString", vr, n, n_values, WR_STRING);
    if (!mm) return fmi3Error;
    for (size_t k = 0; k < n; k++) { /* String variables are scalars: one row each */
        WrStatus s = wr_set_string(c, "fmi3SetString", mm->rows[k], v[k]);
        if (s > worst) worst = s;
    }
    return (fmi3Status)worst;
}

/* n_contacts is fixed by the build: its own value is accepted (before initialisation ends),
 * another is fmi3Error naming it and saying to rebuild. */
FMI3_Export fmi3Status fmi3SetUInt64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 v[],
                                     size_t n_values) {
    Instance *in = c;
    const char *call = "fmi3SetUInt64";
    if (!in || wr3_rows_of(in, call, vr, n, n_values, WR_UINT64) < 0) return fmi3Error;
    if (n > 0 && !wr_phase_is(in, call, PH_CONFIG, PH_INSTANTIATED)) return fmi3Error;
    for (size_t k = 0; k < n; k++)
        if (v[k] != (fmi3UInt64)wr3_n_contacts) {
            wr_say(in, WS_ERROR, "structural parameter `n_contacts` = %g is fixed when a standalone FMU is built "
                   "(built with %g): rebuild the FMU (wheelrail build --standalone) for another number of contacts",
                   (double)v[k], (double)wr3_n_contacts);
            return (fmi3Status)wr_failed(in);
        }
    return fmi3OK;
}

/* The types no variable of these FMUs has: nothing to get or set. */
#define NO_VARIABLES(NAME, TYPE, CONST)                                                                         \
    FMI3_Export fmi3Status NAME(fmi3Instance c, const fmi3ValueReference vr[], size_t n, CONST TYPE v[],          \
                                size_t n_values) {                                                              \
        (void)v; (void)n_values;                                                                                \
        if (n == 0) return fmi3OK;                                                                              \
        if (c) wr_say(c, WS_ERROR, "%s: no variable of this type with value reference %u", #NAME, (unsigned)vr[0]); \
        return fmi3Error;                                                                                       \
    }
NO_VARIABLES(fmi3GetFloat32, fmi3Float32, )
NO_VARIABLES(fmi3GetInt8, fmi3Int8, )
NO_VARIABLES(fmi3GetUInt8, fmi3UInt8, )
NO_VARIABLES(fmi3GetInt16, fmi3Int16, )
NO_VARIABLES(fmi3GetUInt16, fmi3UInt16, )
NO_VARIABLES(fmi3GetUInt32, fmi3UInt32, )
NO_VARIABLES(fmi3GetInt64, fmi3Int64, )
NO_VARIABLES(fmi3SetFloat32, fmi3Float32, const)
NO_VARIABLES(fmi3SetInt8, fmi3Int8, const)
NO_VARIABLES(fmi3SetUInt8, fmi3UInt8, const)
NO_VARIABLES(fmi3SetInt16, fmi3Int16, const)
NO_VARIABLES(fmi3SetUInt16, fmi3UInt16, const)
NO_VARIABLES(fmi3SetUInt32, fmi3UInt32, const)
NO_VARIABLES(fmi3SetInt64, fmi3Int64, const)

/* -- stepping --------------------------------------------------------------------------- */
FMI3_Export fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean no_set_state_prior,
                                  fmi3Boolean *event_handling_needed, fmi3Boolean *terminate, fmi3Boolean *early_return,
                                  fmi3Float64 *last_successful_time) {
    Instance *in = c;
    WrStatus s;
    (void)no_set_state_prior;
    if (!in) return fmi3Error;
    if (!event_handling_needed || !terminate || !early_return || !last_successful_time) {
        wr_say(in, WS_ERROR, "fmi3DoStep: an out-argument (eventHandlingNeeded, terminateSimulation, earlyReturn, "
               "lastSuccessfulTime) is NULL");
        return fmi3Error;
    }
    s = wr_do_step(in, "fmi3DoStep", t, h);
    *event_handling_needed = fmi3False;
    *terminate = fmi3False;
    *early_return = fmi3False;
    *last_successful_time = in->head->time; /* t + h, or t where the step was refused */
    return (fmi3Status)s;
}

/* -- FMU state -------------------------------------------------------------------------- */
FMI3_Export fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *state) {
    return (fmi3Status)wr_get_state(c, "fmi3GetFMUState", state);
}

FMI3_Export fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState state) {
    return (fmi3Status)wr_set_state(c, "fmi3SetFMUState", state);
}

FMI3_Export fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *state) {
    return (fmi3Status)wr_free_state(c, "fmi3FreeFMUState", state);
}

FMI3_Export fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState state, size_t *size) {
    return (fmi3Status)wr_state_size(c, "fmi3SerializedFMUStateSize", state, size);
}

FMI3_Export fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState state, fmi3Byte bytes[], size_t size) {
    return (fmi3Status)wr_serialize_state(c, "fmi3SerializeFMUState", state, bytes, size);
}

FMI3_Export fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte bytes[], size_t size,
                                               fmi3FMUState *state) {
    return (fmi3Status)wr_deserialize_state(c, "fmi3DeserializeFMUState", bytes, size, state);
}
