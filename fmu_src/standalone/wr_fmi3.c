/*
 * The FMI 3.0 co-simulation layer of wheelrail's standalone FMUs: the fmi3 functions over the
 * FMI-independent core (wr_api.c, wr_state.c), the same model, semantics and statuses as the
 * FMI 2.0 layer (docs/fmus.md, "FMI 3.0").  A value reference indexes wr3_vars (wr_fmi3.h):
 * the per-contact variables are arrays whose elements are consecutive rows of wr_vars, sized
 * by the structural parameter n_contacts, which the build fixes (another value is fmi3Error:
 * rebuild).  No event mode, no intermediate update, no early return; the functions for
 * those are in wr_fmi3_other.c.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "wr_fmi3.h"
#include "wr_instance.h"

#define API "fmi3"

static void emit(const Instance *in, WrStatus status, const char *category, const char *text) {
    fmi3LogMessageCallback logger = (fmi3LogMessageCallback)in->logger;
    logger(in->env, (fmi3Status)status, category, text);
}

/* The number of elements of the value references vr[0..n-1] of type `want`; -1 (logged) if a
 * reference is unknown, of another type, or the elements are not nValues. */
static long rows_of(Instance *in, const char *call, const fmi3ValueReference vr[], size_t n, size_t n_values,
                    int want) {
    size_t total = 0;
    for (size_t k = 0; k < n; k++) {
        const Wr3Var *v = vr[k] < (fmi3ValueReference)wr3_n_vars ? &wr3_vars[vr[k]] : NULL;
        if (!v || v->type != want) {
            wr_say(in, WS_ERROR, "%s: no variable of this type with value reference %u", call, (unsigned)vr[k]);
            return -1;
        }
        total += v->kind == WR3_ROWS ? (size_t)v->count : 1;
    }
    if (total != n_values) {
        wr_say(in, WS_ERROR, "%s: nValues is %g, but the value references have %g elements", call,
               (double)n_values, (double)total);
        return -1;
    }
    return (long)total;
}

/* The references of a recent get, or of the last set, and their rows, validated: a master asks
 * for the same few sets of references every step (the coupling's outputs, then the recorded
 * ones), so a repeated call skips rows_of and the gathering. */
typedef struct {
    int valid, want, identity; /* identity: no `time` among them (the elements are the rows' values) */
    size_t n, n_values, m;     /* references, elements, rows */
    size_t cap_vr, cap_rows, cap_slots;
    fmi3ValueReference *vr;
    unsigned *rows;
    int *slots;                /* each row's place in the instance (wr_slot) */
} Memo;

/* *p grown to hold n items of `size` bytes (*cap items now); 0 (logged) if memory runs out. */
static int grow(Instance *in, const char *call, void **p, size_t *cap, size_t n, size_t size) {
    void *grown;
    if (n <= *cap) return 1;
    if (!(grown = realloc(*p, n * size))) {
        wr_say(in, WS_ERROR, "%s: out of memory for %g values", call, (double)n);
        return 0;
    }
    *p = grown;
    *cap = n;
    return 1;
}

/* Gets whose references are remembered: the last N_GETS different ones. */
#define N_GETS 4

/* The layer's buffers (in->layer): the values of one call, grown to its nValues; the memos
 * (gets: the slot the next new one takes is `next`, round robin). */
typedef struct {
    size_t cap;
    double *values;
    Memo get[N_GETS], set;
    int next;
} Buffers;

static Buffers *buffers(Instance *in, const char *call, size_t n) {
    Buffers *b = in->layer;
    void *store = b->values;
    int ok = grow(in, call, &store, &b->cap, n, sizeof *b->values);
    b->values = store;
    return ok ? b : NULL;
}

static inline int same_references(const Memo *mm, const fmi3ValueReference vr[], size_t n, size_t n_values, int want) {
    if (!mm->valid || mm->want != want || mm->n != n || mm->n_values != n_values) return 0;
    for (size_t k = 0; k < n; k++)
        if (mm->vr[k] != vr[k]) return 0;
    return 1;
}

/* A new memo in *mm (rows_of's checks, the rows gathered), or NULL (logged). */
static const Memo *memo_make(Instance *in, Memo *mm, const char *call, const fmi3ValueReference vr[], size_t n,
                             size_t n_values, int want) {
    mm->valid = 0;
    if (rows_of(in, call, vr, n, n_values, want) < 0) return NULL;
    void *vr_store = mm->vr, *rows_store = mm->rows, *slots_store = mm->slots;
    int ok = grow(in, call, &vr_store, &mm->cap_vr, n, sizeof *mm->vr) &&
             grow(in, call, &rows_store, &mm->cap_rows, n_values, sizeof *mm->rows) &&
             grow(in, call, &slots_store, &mm->cap_slots, n_values, sizeof *mm->slots);
    mm->vr = vr_store;
    mm->rows = rows_store;
    mm->slots = slots_store;
    if (!ok) return NULL;
    mm->m = 0;
    mm->identity = 1;
    for (size_t k = 0; k < n; k++) {
        const Wr3Var *v = &wr3_vars[vr[k]];
        if (v->kind == WR3_ROWS)
            for (int i = 0; i < v->count; i++, mm->m++) {
                mm->rows[mm->m] = (unsigned)(v->first + i);
                mm->slots[mm->m] = wr_slot(in, mm->rows[mm->m]);
            }
        else
            mm->identity = 0;
    }
    if (n > 0) memcpy(mm->vr, vr, n * sizeof *vr);
    mm->n = n;
    mm->n_values = n_values;
    mm->want = want;
    mm->valid = 1;
    return mm;
}

/* The memo of vr[0..n-1] (type `want`, nValues elements): the last one if the same references
 * (*hit = 1), else made now by memo_make; NULL (logged) if they are wrong or memory runs out. */
static inline const Memo *memo_of(Instance *in, Memo *mm, const char *call, const fmi3ValueReference vr[],
                                  size_t n, size_t n_values, int want, int *hit) {
    *hit = same_references(mm, vr, n, n_values, want);
    return *hit ? mm : memo_make(in, mm, call, vr, n, n_values, want);
}

/* The memo of a get of vr[0..n-1]: a remembered one, else made now in the next slot; NULL
 * (logged) if the references are wrong or memory runs out. */
static const Memo *get_memo(Instance *in, const char *call, const fmi3ValueReference vr[], size_t n,
                            size_t n_values, int want) {
    Buffers *b = in->layer;
    Memo *mm = &b->get[b->next];
    for (int k = 0; k < N_GETS; k++)
        if (same_references(&b->get[k], vr, n, n_values, want)) return &b->get[k];
    b->next = (b->next + 1) % N_GETS;
    return memo_make(in, mm, call, vr, n, n_values, want);
}

static void free_layer(Instance *in) {
    Buffers *b = in ? in->layer : NULL;
    if (!b) return;
    for (int k = 0; k < N_GETS; k++) free(b->get[k].vr), free(b->get[k].rows), free(b->get[k].slots);
    free(b->values), free(b->set.vr), free(b->set.rows), free(b->set.slots);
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
    if (!in->layer || !buffers(in, call, (size_t)wr_n_vars + 1)) {
        wr_say(&probe, WS_ERROR, "%s: out of memory", call);
        free_layer(in);
        wr_free_instance(in);
        return NULL;
    }
    return in;
}

FMI3_Export void fmi3FreeInstance(fmi3Instance c) {
    free_layer(c);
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
 * the phase), straight into x unless `time` is among them. */
static fmi3Status get_numbers(Instance *in, const char *call, const fmi3ValueReference vr[], size_t n, double *x,
                              size_t n_values, int want) {
    const Memo *mm;
    Buffers *b;
    size_t m = 0, at = 0;
    if (!in || !(mm = get_memo(in, call, vr, n, n_values, want))) return fmi3Error;
    if (mm->identity) return wr_get_slots(in, call, mm->slots, mm->m, x) == WS_OK ? fmi3OK : fmi3Error;
    if (!(b = buffers(in, call, n_values)) || wr_get_slots(in, call, mm->slots, mm->m, b->values) != WS_OK)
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

/* The master's every-step call: the references of a remembered get, no `time` among them, go
 * straight to the core by their slots (the memo's rows were checked when it was made); anything
 * else the long way. */
FMI3_Export fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 v[],
                                      size_t n_values) {
    Instance *in = c;
    const Memo *get = in ? ((Buffers *)in->layer)->get : NULL;
    for (int k = 0; get && k < N_GETS; k++)
        if (get[k].identity && same_references(&get[k], vr, n, n_values, WR_REAL))
            return wr_get_slots(in, "fmi3GetFloat64", get[k].slots, get[k].m, v) == WS_OK ? fmi3OK : fmi3Error;
    return get_numbers(c, "fmi3GetFloat64", vr, n, v, n_values, WR_REAL);
}

/* Int32 and Boolean through doubles, one element at a time. */
static fmi3Status get_ints(Instance *in, const char *call, const fmi3ValueReference vr[], size_t n,
                           fmi3Int32 *ints, fmi3Boolean *bools, size_t n_values, int want) {
    double x;
    size_t at = 0;
    if (!in || get_numbers(in, call, vr, 0, &x, 0, want) != fmi3OK) return fmi3Error; /* the phase */
    if (rows_of(in, call, vr, n, n_values, want) < 0) return fmi3Error;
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
    if (rows_of(in, "fmi3GetString", vr, n, n_values, WR_STRING) < 0) return fmi3Error;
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
    if (!in || rows_of(in, "fmi3GetUInt64", vr, n, n_values, WR_UINT64) < 0) return fmi3Error;
    for (size_t k = 0; k < n; k++) v[k] = (fmi3UInt64)wr3_n_contacts;
    return fmi3OK;
}

/* -- setters ---------------------------------------------------------------------------- */
/* Check the references and nValues (all known, of the type, settable now: otherwise nothing
 * is set); their memo (the rows, one per element), or NULL: refused.  The rows of a memo were
 * checked against the core's table when it was made; a repeated call checks the phase only. */
static const Memo *set_allowed(Instance *in, const char *call, const fmi3ValueReference vr[], size_t n,
                               size_t n_values, int want) {
    const Memo *mm;
    int hit;
    if (!in || !(mm = memo_of(in, &((Buffers *)in->layer)->set, call, vr, n, n_values, want, &hit))) return NULL;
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

static fmi3Status set_numbers(Instance *in, const char *call, const fmi3ValueReference vr[], size_t n,
                              const double *x, const fmi3Int32 *ints, const fmi3Boolean *bools, size_t n_values,
                              int want) {
    const Memo *mm = set_allowed(in, call, vr, n, n_values, want);
    return mm ? set_rows(in, call, mm, x, ints, bools, want) : fmi3Error;
}

/* The master's every-step call: the references of the last set (no `time` among them, not in
 * Configuration Mode) need the phase checked only; anything else the long way (set_allowed). */
FMI3_Export fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                      const fmi3Float64 v[], size_t n_values) {
    Instance *in = c;
    const char *call = "fmi3SetFloat64";
    const Memo *mm = in ? &((Buffers *)in->layer)->set : NULL;
    if (mm && mm->identity && in->head->phase != PH_CONFIG && same_references(mm, vr, n, n_values, WR_REAL))
        return wr_set_allowed(in, call, mm->rows, 0, WR_REAL) ? set_rows(in, call, mm, v, NULL, NULL, WR_REAL)
                                                              : fmi3Error;
    return set_numbers(c, call, vr, n, v, NULL, NULL, n_values, WR_REAL);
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
    if (!in || rows_of(in, call, vr, n, n_values, WR_UINT64) < 0) return fmi3Error;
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
