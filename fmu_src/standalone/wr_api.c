/*
 * The FMI-independent core of wheelrail's standalone FMUs, around one model (wr_fmu_model:
 * initial / advance / outputs of a flat state of doubles); wr_fmi2.c and wr_fmi3.c are the
 * FMI 2.0 and FMI 3.0 layers over it.
 *
 * Input semantics (parameter input_mode), as wheelrail.cosim.component.SampledComponent:
 *   "sample" (standard FMI): the input set at communication point t is the value at t; the
 *     step that ends at t stays pending until the next doStep, and reading outputs after
 *     setting the input re-runs it with that end value (direct feedthrough);
 *   "step-end": the input set before doStep(t, h) is the value at t + h; outputs change
 *     only in doStep (for masters that iterate whole steps with rollback).
 * Statuses (docs/fmus.md): an invalid parameter is Error with a log message; a call out of
 * order is Error; a non-finite input, or a step whose outputs would not be finite, is
 * Discard (the FMU stays at t); every refusal is logged through the FMI logger.
 * The instance's dynamic data is one block of bytes without pointers, so an FMU state is a
 * copy of it and its serialisation those bytes behind a header (wr_state.c).  No global
 * mutable state.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "wr_instance.h"

int wr_index_in(const WrVar *vars, int n, const char *name) {
    for (int i = 0; i < n; i++)
        if (strcmp(vars[i].name, name) == 0) return i;
    return -1;
}

int wr_index(const char *name) { return wr_index_in(wr_vars, wr_n_vars, name); }

/* -- logging ------------------------------------------------------------------------ */
void wr_say(const Instance *in, WrStatus status, const char *fmt, ...) {
    char text[WR_MSG + 256];
    va_list ap;
    if (!in->logger || (status == WS_OK && !in->logging)) return;
    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    for (char *p = text; *p; p++)
        if (*p == '%') *p = '#'; /* an FMI 2.0 logger takes the message as a format */
    in->emit(in, status, status >= WS_ERROR ? "logStatusError" : "logAll", text);
}

static WrStatus refuse(Instance *in, WrStatus status, const char *fmt, const char *arg) {
    wr_say(in, status, fmt, arg);
    return status;
}

/* An error of an allowed call: the instance goes to the error state (FMI 2.0 and 3.0), where
 * only the getters, the FMU-state functions, Reset and FreeInstance are accepted. */
WrStatus wr_failed(Instance *in) {
    in->head->phase = PH_ERROR;
    return WS_ERROR;
}

/* -- component semantics ------------------------------------------------------------ */
static WrModelArgs args(Instance *in) {
    WrModelArgs m;
    m.values = in->values;
    m.work = in->work;
    return m;
}

static void input_values(Instance *in, double *u) {
    for (int i = 0; i < in->n_in; i++) u[i] = in->values[in->in_index[i]];
}

/* The state at the current communication point (NULL with in->msg on failure). */
static const double *current(Instance *in, int *code) {
    Head *h = in->head;
    WrModelArgs m = args(in);
    double u[MAX_INPUTS];
    *code = WR_OK;
    if (h->mode == MODE_STEP_END && h->has_accepted) return in->accepted;
    if (!h->has_pending) {
        input_values(in, u);
        if (!h->has_accepted)
            *code = wr_fmu_model->initial(&m, u, in->pending, in->msg);
        else
            *code = wr_fmu_model->advance(&m, in->accepted, u, h->step_t_end, h->step_h, in->pending, in->msg);
        if (*code != WR_OK) return NULL;
        h->has_pending = 1;
    }
    return in->pending;
}

/* Without an input_mode parameter (WheelRail.fmu) "step-end": F_ext set before doStep(t, H)
 * is held over the step, and outputs change only in doStep. */
static int read_mode(Instance *in) {
    int i = wr_index("input_mode");
    return i < 0 || (int)in->values[i] == 1 ? MODE_STEP_END : MODE_SAMPLE;
}

static void reset_values(Instance *in) {
    memset(in->dyn, 0, in->dyn_size);
    for (int i = 0; i < wr_n_vars; i++) in->values[i] = wr_vars[i].start;
    in->head->phase = PH_INSTANTIATED;
}

/* -- instantiation ---------------------------------------------------------------------- */
void wr_free_instance(Instance *in) {
    if (!in) return;
    wr_free_states(in);
    if (in->work) wr_fmu_model->destroy(in->work);
    free(in->name); free(in->out_index); free(in->dyn); free(in->backup); free(in->scratch); free(in->out);
    free(in->layer);
    free(in);
}

Instance *wr_instantiate(const Instance *probe, const char *call) {
    Instance *in = calloc(1, sizeof *in);
    if (!in) return NULL;
    *in = *probe;
    in->name = malloc(strlen(probe->name) + 1);
    in->n_state = wr_fmu_model->state_size();
    in->out_index = calloc((size_t)wr_n_vars, sizeof(int));
    for (int i = 0; i < wr_n_vars; i++) {
        if (wr_vars[i].causality == WR_INPUT && in->n_in < MAX_INPUTS) in->in_index[in->n_in++] = i;
        if (wr_vars[i].causality == WR_OUTPUT && in->out_index) in->out_index[in->n_out++] = i;
    }
    in->dyn_size = sizeof(Head) + sizeof(double) * (size_t)(wr_n_vars + 2 * in->n_state);
    in->dyn = calloc(1, in->dyn_size);
    in->backup = calloc(1, in->dyn_size);
    in->scratch = calloc((size_t)in->n_state + 1, sizeof(double));
    in->out = calloc((size_t)wr_n_vars + 1, sizeof(double));
    in->work = wr_fmu_model->create(wr_vars, wr_n_vars, probe->resources, in->msg);
    in->resources = NULL; /* the host's string: valid only during the call */
    if (!in->name || !in->out_index || !in->dyn || !in->backup || !in->scratch || !in->out || !in->work) {
        wr_say(probe, WS_ERROR, "%s: %s", call, in->msg[0] ? in->msg : "out of memory");
        wr_free_instance(in);
        return NULL;
    }
    strcpy(in->name, probe->name);
    in->head = (Head *)(void *)in->dyn;
    in->values = (double *)(void *)(in->dyn + sizeof(Head));
    in->accepted = in->values + wr_n_vars;
    in->pending = in->accepted + in->n_state;
    reset_values(in);
    return in;
}

/* Logging is on or off as a whole (the categories are not told apart); a NULL category is
 * ignored with a warning, a NULL array of n > 0 of them is an error. */
WrStatus wr_set_debug_logging(Instance *in, const char *call, int on, size_t n, const char *const cats[]) {
    WrStatus status = WS_OK;
    if (!in) return WS_ERROR;
    if (n > 0 && !cats) {
        wr_say(in, WS_ERROR, "%s: %g categories but no array of them", call, (double)n);
        return WS_ERROR;
    }
    for (size_t k = 0; k < n; k++)
        if (!cats[k]) {
            wr_say(in, WS_WARNING, "%s: category %g is NULL; ignored", call, (double)k + 1);
            status = WS_WARNING;
        }
    in->logging = on;
    return status;
}

/* -- life cycle ------------------------------------------------------------------------- */
int wr_phase_is(Instance *in, const char *call, int a, int b) {
    if (!in) return 0;
    if (in->head->phase == a || in->head->phase == b) return 1;
    wr_say(in, WS_ERROR, "%s: not allowed in this state of the FMU (phase %d)", call, in->head->phase);
    return 0;
}

WrStatus wr_setup_experiment(Instance *in, const char *call, double start) {
    if (!wr_phase_is(in, call, PH_INSTANTIATED, PH_INSTANTIATED)) return WS_ERROR;
    if (!isfinite(start)) {
        wr_say(in, WS_ERROR, "%s: the start time must be finite, got %g", call, start);
        return wr_failed(in);
    }
    in->head->time = start;
    in->head->has_time = 1;
    if (start != 0.0) {
        wr_say(in, WS_WARNING, "start time %g s: the wheel starts at x = 0 at t = 0", start);
        return WS_WARNING;
    }
    return WS_OK;
}

WrStatus wr_enter_initialization(Instance *in, const char *call) {
    if (!wr_phase_is(in, call, PH_INSTANTIATED, PH_INSTANTIATED)) return WS_ERROR;
    in->head->phase = PH_INIT;
    return WS_OK;
}

WrStatus wr_exit_initialization(Instance *in, const char *call) {
    WrModelArgs m;
    int code;
    if (!wr_phase_is(in, call, PH_INIT, PH_INIT)) return WS_ERROR;
    m = args(in);
    if (wr_fmu_model->check(&m, in->msg) != WR_OK) {
        in->head->phase = PH_ERROR;
        return refuse(in, WS_ERROR, "invalid parameter: %s", in->msg);
    }
    in->head->mode = read_mode(in);
    if (!in->head->has_time) in->head->time = 0.0, in->head->has_time = 1;
    in->head->has_pending = 0;
    if (in->head->mode == MODE_STEP_END) { /* the start state is fixed now */
        if (!current(in, &code)) {
            in->head->phase = PH_ERROR;
            return refuse(in, WS_ERROR, "initial state: %s", in->msg);
        }
        memcpy(in->accepted, in->pending, sizeof(double) * (size_t)in->n_state);
        in->head->has_accepted = 1;
        in->head->has_pending = 0;
    }
    in->head->phase = PH_RUN;
    return WS_OK;
}

WrStatus wr_terminate(Instance *in, const char *call) {
    if (!wr_phase_is(in, call, PH_RUN, PH_RUN)) return WS_ERROR;
    in->head->phase = PH_TERMINATED;
    return WS_OK;
}

void wr_reset(Instance *in) { reset_values(in); }

/* -- getters ---------------------------------------------------------------------------- */
/* Fill in->out with the outputs at the current point; 0 (and NaN outputs) if none. */
static int compute_outputs(Instance *in) {
    WrModelArgs m = args(in);
    int code;
    const double *s;
    int phase = in->head->phase;
    if (phase != PH_INIT && phase != PH_RUN) return 0;
    if (phase == PH_INIT) {
        in->head->mode = read_mode(in);
        if (wr_fmu_model->check(&m, in->msg) != WR_OK) return 0;
    }
    s = current(in, &code);
    if (!s) return 0;
    wr_fmu_model->outputs(&m, s, in->out);
    return 1;
}

int wr_slot(const Instance *in, unsigned row) {
    int j = 0;
    if (wr_vars[row].causality != WR_OUTPUT) return -1 - (int)row;
    while (j < in->n_out && in->out_index[j] != (int)row) j++;
    return j;
}

/* Whether values can be read now (logged if not). */
static int readable(Instance *in, const char *call) {
    if (in->head->phase == PH_INSTANTIATED || in->head->phase == PH_CONFIG) {
        wr_say(in, WS_ERROR, "%s: not allowed before %sEnterInitializationMode", call, in->api);
        return 0;
    }
    return 1;
}

/* The value at a slot (wr_slot); the outputs computed once per call (*computed: -1 not yet, 1
 * done, 0 unavailable: NaN). */
static inline double value_at(Instance *in, int slot, int *computed) {
    if (slot < 0) return in->values[-1 - slot];
    if (*computed < 0) *computed = compute_outputs(in);
    return *computed ? in->out[slot] : NAN;
}

WrStatus wr_get_values(Instance *in, const char *call, const unsigned rows[], size_t n, double *out, int want) {
    int computed = -1;
    if (!in || !readable(in, call)) return WS_ERROR;
    for (size_t k = 0; k < n; k++) {
        if (rows[k] >= (unsigned)wr_n_vars || wr_vars[rows[k]].type != want) {
            wr_say(in, WS_ERROR, "%s: no variable of this type with value reference %u", call, rows[k]);
            return WS_ERROR;
        }
        out[k] = value_at(in, wr_slot(in, rows[k]), &computed);
    }
    return WS_OK;
}

WrStatus wr_get_slots(Instance *in, const char *call, const int slots[], size_t n, double *out) {
    int computed = -1;
    if (!in || !readable(in, call)) return WS_ERROR;
    for (size_t k = 0; k < n; k++) out[k] = value_at(in, slots[k], &computed);
    return WS_OK;
}

/* -- setters ---------------------------------------------------------------------------- */
static int refs_ok(Instance *in, const char *call, const unsigned rows[], size_t n, int want) {
    for (size_t k = 0; k < n; k++)
        if (rows[k] >= (unsigned)wr_n_vars || wr_vars[rows[k]].type != want) {
            wr_say(in, WS_ERROR, "%s: no variable of this type with value reference %u; nothing set", call, rows[k]);
            return 0;
        }
    return 1;
}

int wr_set_allowed(Instance *in, const char *call, const unsigned rows[], size_t n, int want) {
    if (!in) return 0;
    if (!refs_ok(in, call, rows, n, want)) return 0;
    if (in->head->phase == PH_TERMINATED || in->head->phase == PH_ERROR) {
        wr_say(in, WS_ERROR, "%s: not allowed after the FMU terminated or failed (%sReset starts over)", call,
               in->api);
        return 0;
    }
    return 1;
}

/* A parameter fixed at build time set to another value: logged, the error state. */
static WrStatus refuse_build_value(Instance *in, const WrVar *var, double x) {
    if (var->type == WR_STRING)
        wr_say(in, WS_ERROR, "parameter `%s` = \"%s\" is fixed when a standalone FMU is built (built with \"%s\"): "
            "rebuild the FMU (wheelrail build --standalone) for another value", var->name,
            var->choices[(int)x], var->choices[(int)var->start]);
    else
        wr_say(in, WS_ERROR, "parameter `%s` = %.17g is fixed when a standalone FMU is built (built with %.17g): "
            "rebuild the FMU (wheelrail build --standalone) for another value", var->name, x, var->start);
    return wr_failed(in);
}

WrStatus wr_set_value(Instance *in, const char *call, unsigned row, double x, int want) {
    const WrVar *var;
    int phase = in->head->phase;
    if (row >= (unsigned)wr_n_vars || wr_vars[row].type != want) {
        wr_say(in, WS_ERROR, "%s: no variable of this type with value reference %u", call, row);
        return WS_ERROR;
    }
    var = &wr_vars[row];
    if (var->causality == WR_OUTPUT || var->causality == WR_CALCULATED) {
        wr_say(in, WS_ERROR, "`%s` is %s and cannot be set", var->name,
            var->causality == WR_OUTPUT ? "an output" : "a calculated parameter");
        return wr_failed(in);
    }
    if (phase == PH_TERMINATED || phase == PH_ERROR)
        return refuse(in, WS_ERROR, "`%s` cannot be set after the FMU terminated or failed", var->name);
    if (var->causality == WR_INPUT) {
        in->values[row] = x;
        if (in->head->mode == MODE_SAMPLE || !in->head->has_accepted) in->head->has_pending = 0;
        return WS_OK;
    }
    if (var->kind == WR_BUILD && x != var->start && !(isnan(x) && isnan(var->start)))
        return refuse_build_value(in, var, x);
    if (phase == PH_RUN && var->kind != WR_TUNABLE) /* as the Python FMUs: ignored, with a warning */
        return refuse(in, WS_WARNING, "`%s` is a fixed parameter: set it before initialisation ends; ignored",
                      var->name);
    if (phase == PH_RUN) { /* tunable: the new value must be valid, and applies from the next evaluation */
        double old = in->values[row];
        WrModelArgs m;
        in->values[row] = x;
        m = args(in);
        if (wr_fmu_model->check(&m, in->msg) != WR_OK) {
            in->values[row] = old;
            wr_say(in, WS_ERROR, "invalid parameter: %s; the previous value is kept", in->msg);
            return wr_failed(in);
        }
        in->head->has_pending = 0;
        return WS_OK;
    }
    in->values[row] = x;
    in->head->has_pending = 0; /* outputs read in initialisation follow the parameters */
    return WS_OK;
}

WrStatus wr_set_string(Instance *in, const char *call, unsigned row, const char *value) {
    const WrVar *var = row < (unsigned)wr_n_vars ? &wr_vars[row] : NULL;
    int j = 0;
    if (!var || var->type != WR_STRING) {
        wr_say(in, WS_ERROR, "%s: no String variable with value reference %u", call, row);
        return WS_ERROR;
    }
    while (var->choices[j] && (!value || strcmp(var->choices[j], value) != 0)) j++;
    if (var->choices[j]) return wr_set_value(in, call, row, (double)j, WR_STRING);
    char allowed[WR_MSG] = "";
    for (int i = 0; var->choices[i]; i++) {
        size_t len = strlen(allowed);
        snprintf(allowed + len, sizeof allowed - len, "%s\"%s\"", i ? " | " : "", var->choices[i]);
    }
    wr_say(in, WS_ERROR, "invalid parameter: `%s` must be one of %s in this standalone FMU, got \"%s\"%s",
        var->name, allowed, value ? value : "(null)",
        var->kind == WR_BUILD ? " (fixed when the FMU is built: rebuild it, wheelrail build --standalone)" : "");
    return in->head->phase == PH_TERMINATED || in->head->phase == PH_ERROR ? WS_ERROR : wr_failed(in);
}

/* -- stepping --------------------------------------------------------------------------- */
/* A refused step: the FMU as before it (restore: from in->backup; else nothing was changed). */
static WrStatus step_refused(Instance *in, int restore, WrStatus status, double t, const char *why) {
    if (restore) memcpy(in->dyn, in->backup, in->dyn_size);
    wr_say(in, status, "doStep(%.17g) refused: %s; the FMU stays at t", t, why);
    return status == WS_ERROR ? wr_failed(in) : status;
}

static int outputs_finite(const Instance *in) {
    for (int j = 0; j < in->n_out; j++)
        if (!isfinite(in->out[j])) return 0;
    return 1;
}

WrStatus wr_do_step(Instance *in, const char *call, double t, double h) {
    Head *hd;
    WrModelArgs m;
    double u[MAX_INPUTS];
    int code;
    const double *s;
    if (!wr_phase_is(in, call, PH_RUN, PH_RUN)) return WS_ERROR;
    hd = in->head;
    input_values(in, u);
    for (int i = 0; i < in->n_in; i++)
        if (!isfinite(u[i]))
            return refuse(in, WS_DISCARD, "doStep refused: input `%s` must be finite", wr_vars[in->in_index[i]].name);
    if (!(isfinite(h) && h > 0.0)) {
        wr_say(in, WS_ERROR, "doStep refused: the step size must be finite and > 0 s, got %g", h);
        return wr_failed(in);
    }
    if (!isfinite(t) || fabs(t - hd->time) > fmax(TIME_RTOL * fmax(fabs(t), fabs(hd->time)), TIME_ATOL)) {
        wr_say(in, WS_ERROR, "doStep refused: from t = %.17g s, but the FMU is at t = %.17g s (time may not go "
            "backwards or skip ahead; restore an FMU state to go back)", t, hd->time);
        return wr_failed(in);
    }
    m = args(in);
    if (hd->mode == MODE_STEP_END) { /* the step into scratch, kept once its outputs are finite */
        code = wr_fmu_model->advance(&m, in->accepted, u, t + h, h, in->scratch, in->msg);
        if (code != WR_OK) return step_refused(in, 0, code == WR_REFUSED ? WS_DISCARD : WS_ERROR, t, in->msg);
        wr_fmu_model->outputs(&m, in->scratch, in->out);
        if (!outputs_finite(in)) return step_refused(in, 0, WS_DISCARD, t, "the outputs would not be finite");
        memcpy(in->accepted, in->scratch, sizeof(double) * (size_t)in->n_state);
        hd->time = t + h;
        return WS_OK;
    }
    memcpy(in->backup, in->dyn, in->dyn_size);
    s = current(in, &code);
    if (!s) return step_refused(in, 1, code == WR_REFUSED ? WS_DISCARD : WS_ERROR, t, in->msg);
    memcpy(in->accepted, s, sizeof(double) * (size_t)in->n_state);
    hd->has_accepted = 1;
    hd->has_pending = 0;
    hd->has_step = 1;
    hd->step_t_end = t + h;
    hd->step_h = h;
    s = current(in, &code);
    if (!s) return step_refused(in, 1, code == WR_REFUSED ? WS_DISCARD : WS_ERROR, t, in->msg);
    wr_fmu_model->outputs(&m, s, in->out);
    if (!outputs_finite(in)) return step_refused(in, 1, WS_DISCARD, t, "the outputs would not be finite");
    hd->time = t + h;
    return WS_OK;
}
