/*
 * The FMI 2.0 co-simulation layer of wheelrail's standalone FMUs, around one model
 * (wr_fmu_model: initial / advance / outputs of a flat state of doubles).
 *
 * Input semantics (parameter input_mode), as wheelrail.cosim.component.SampledComponent:
 *   "sample" (standard FMI): the input set at communication point t is the value at t; the
 *     step that ends at t stays pending until the next doStep, and reading outputs after
 *     setting the input re-runs it with that end value (direct feedthrough);
 *   "step-end": the input set before doStep(t, h) is the value at t + h; outputs change
 *     only in doStep (for masters that iterate whole steps with rollback).
 * Statuses (docs/fmus.md): an invalid parameter is fmi2Error with a log message; a call out of
 * order is fmi2Error; a non-finite input, or a step whose outputs would not be finite, is
 * fmi2Discard (the FMU stays at t); every refusal is logged through the FMI logger.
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
void wr_say(Instance *in, fmi2Status status, const char *fmt, ...) {
    char text[WR_MSG + 256];
    va_list ap;
    if (!in->logger || (status == fmi2OK && !in->logging)) return;
    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    for (char *p = text; *p; p++)
        if (*p == '%') *p = '#'; /* the logger takes the message as a format */
    in->logger(in->env, in->name, status, status >= fmi2Error ? "logStatusError" : "logAll", text);
}

static fmi2Status refuse(Instance *in, fmi2Status status, const char *fmt, const char *arg) {
    wr_say(in, status, fmt, arg);
    return status;
}

/* An error of an allowed call: the instance goes to the error state (FMI 2.0), where only the
 * getters, the FMU-state functions, fmi2Reset and fmi2FreeInstance are accepted. */
fmi2Status wr_failed(Instance *in) {
    in->head->phase = PH_ERROR;
    return fmi2Error;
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
FMI2_Export const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
FMI2_Export const char *fmi2GetVersion(void) { return fmi2Version; }

FMI2_Export fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                                          const fmi2CallbackFunctions *cb, fmi2Boolean visible,
                                          fmi2Boolean logging) {
    Instance probe;
    (void)resources;
    (void)visible;
    memset(&probe, 0, sizeof probe);
    probe.name = (char *)(name ? name : "?");
    probe.logger = cb ? cb->logger : NULL;
    probe.env = cb ? cb->componentEnvironment : NULL;
    if (type != fmi2CoSimulation) {
        wr_say(&probe, fmi2Error, "fmi2Instantiate: this FMU is for co-simulation only");
        return NULL;
    }
    if (!guid || strcmp(guid, wr_guid) != 0) {
        wr_say(&probe, fmi2Error, "fmi2Instantiate: GUID %s does not match this FMU's %s", guid ? guid : "(null)",
            wr_guid);
        return NULL;
    }
    Instance *in = calloc(1, sizeof *in);
    if (!in) return NULL;
    *in = probe;
    in->logging = logging;
    in->name = malloc(strlen(probe.name) + 1);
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
    in->work = wr_fmu_model->create(wr_vars, wr_n_vars);
    if (!in->name || !in->out_index || !in->dyn || !in->backup || !in->scratch || !in->out || !in->work) {
        wr_say(&probe, fmi2Error, "fmi2Instantiate: out of memory");
        if (in->work) wr_fmu_model->destroy(in->work);
        free(in->name); free(in->out_index); free(in->dyn); free(in->backup); free(in->scratch); free(in->out);
        free(in);
        return NULL;
    }
    strcpy(in->name, probe.name);
    in->head = (Head *)(void *)in->dyn;
    in->values = (double *)(void *)(in->dyn + sizeof(Head));
    in->accepted = in->values + wr_n_vars;
    in->pending = in->accepted + in->n_state;
    reset_values(in);
    return in;
}

FMI2_Export void fmi2FreeInstance(fmi2Component c) {
    Instance *in = c;
    if (!in) return;
    wr_free_states(in);
    wr_fmu_model->destroy(in->work);
    free(in->name); free(in->out_index); free(in->dyn); free(in->backup); free(in->scratch); free(in->out);
    free(in);
}

/* Logging is on or off as a whole (the categories are not told apart); a NULL category is
 * ignored with fmi2Warning, a NULL array of n > 0 of them is fmi2Error. */
FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    Instance *in = c;
    fmi2Status status = fmi2OK;
    if (!in) return fmi2Error;
    if (n > 0 && !cats) {
        wr_say(in, fmi2Error, "fmi2SetDebugLogging: %g categories but no array of them", (double)n);
        return fmi2Error;
    }
    for (size_t k = 0; k < n; k++)
        if (!cats[k]) {
            wr_say(in, fmi2Warning, "fmi2SetDebugLogging: category %g is NULL; ignored", (double)k + 1);
            status = fmi2Warning;
        }
    in->logging = on;
    return status;
}

/* -- life cycle ------------------------------------------------------------------------- */
static int phase_is(Instance *in, const char *call, int a, int b) {
    if (!in) return 0;
    if (in->head->phase == a || in->head->phase == b) return 1;
    wr_say(in, fmi2Error, "%s: not allowed in this state of the FMU (phase %d)", call, in->head->phase);
    return 0;
}

FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol,
                                           fmi2Real start, fmi2Boolean stop_defined, fmi2Real stop) {
    Instance *in = c;
    (void)tol_defined; (void)tol; (void)stop_defined; (void)stop;
    if (!phase_is(in, "fmi2SetupExperiment", PH_INSTANTIATED, PH_INSTANTIATED)) return fmi2Error;
    if (!isfinite(start)) {
        wr_say(in, fmi2Error, "fmi2SetupExperiment: the start time must be finite, got %g", start);
        return wr_failed(in);
    }
    in->head->time = start;
    in->head->has_time = 1;
    if (start != 0.0) {
        wr_say(in, fmi2Warning, "start time %g s: the wheel starts at x = 0 at t = 0", start);
        return fmi2Warning;
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance *in = c;
    if (!phase_is(in, "fmi2EnterInitializationMode", PH_INSTANTIATED, PH_INSTANTIATED)) return fmi2Error;
    in->head->phase = PH_INIT;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *in = c;
    WrModelArgs m;
    int code;
    if (!phase_is(in, "fmi2ExitInitializationMode", PH_INIT, PH_INIT)) return fmi2Error;
    m = args(in);
    if (wr_fmu_model->check(&m, in->msg) != WR_OK) {
        in->head->phase = PH_ERROR;
        return refuse(in, fmi2Error, "invalid parameter: %s", in->msg);
    }
    in->head->mode = read_mode(in);
    if (!in->head->has_time) in->head->time = 0.0, in->head->has_time = 1;
    in->head->has_pending = 0;
    if (in->head->mode == MODE_STEP_END) { /* the start state is fixed now */
        if (!current(in, &code)) {
            in->head->phase = PH_ERROR;
            return refuse(in, fmi2Error, "initial state: %s", in->msg);
        }
        memcpy(in->accepted, in->pending, sizeof(double) * (size_t)in->n_state);
        in->head->has_accepted = 1;
        in->head->has_pending = 0;
    }
    in->head->phase = PH_RUN;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2Terminate(fmi2Component c) {
    Instance *in = c;
    if (!phase_is(in, "fmi2Terminate", PH_RUN, PH_RUN)) return fmi2Error;
    in->head->phase = PH_TERMINATED;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2Reset(fmi2Component c) {
    Instance *in = c;
    if (!in) return fmi2Error;
    reset_values(in);
    return fmi2OK;
}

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

static fmi2Status get_values(Instance *in, const char *call, const fmi2ValueReference vr[], size_t n,
                             double *out, int want) {
    int computed = -1;
    if (!in) return fmi2Error;
    if (in->head->phase == PH_INSTANTIATED) {
        wr_say(in, fmi2Error, "%s: not allowed before fmi2EnterInitializationMode", call);
        return fmi2Error;
    }
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= (fmi2ValueReference)wr_n_vars || wr_vars[vr[k]].type != want) {
            wr_say(in, fmi2Error, "%s: no variable of this type with value reference %u", call, (unsigned)vr[k]);
            return fmi2Error;
        }
        const WrVar *var = &wr_vars[vr[k]];
        if (var->causality != WR_OUTPUT) {
            out[k] = in->values[vr[k]];
            continue;
        }
        if (computed < 0) computed = compute_outputs(in);
        int j = 0;
        while (j < in->n_out && in->out_index[j] != (int)vr[k]) j++;
        out[k] = computed ? in->out[j] : NAN;
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    return get_values(c, "fmi2GetReal", vr, n, value, WR_REAL);
}

static fmi2Status get_ints(Instance *in, const char *call, const fmi2ValueReference vr[], size_t n, int *value,
                           int want) {
    double x;
    if (!in || get_values(in, call, vr, 0, &x, want) != fmi2OK) return fmi2Error; /* the phase */
    for (size_t k = 0; k < n; k++) {
        fmi2Status s = get_values(in, call, vr + k, 1, &x, want);
        if (s != fmi2OK) return s;
        value[k] = isfinite(x) ? (int)x : 0;
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    return get_ints(c, "fmi2GetInteger", vr, n, v, WR_INTEGER);
}

FMI2_Export fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    return get_ints(c, "fmi2GetBoolean", vr, n, v, WR_BOOLEAN);
}

FMI2_Export fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    Instance *in = c;
    double x;
    if (!in || get_values(in, "fmi2GetString", vr, 0, &x, WR_STRING) != fmi2OK) return fmi2Error; /* the phase */
    for (size_t k = 0; k < n; k++) {
        fmi2Status s = get_values(in, "fmi2GetString", vr + k, 1, &x, WR_STRING);
        if (s != fmi2OK) return s;
        v[k] = wr_vars[vr[k]].choices[(int)x];
    }
    return fmi2OK;
}

/* -- setters ---------------------------------------------------------------------------- */
static int refs_ok(Instance *in, const char *call, const fmi2ValueReference vr[], size_t n, int want) {
    for (size_t k = 0; k < n; k++)
        if (vr[k] >= (fmi2ValueReference)wr_n_vars || wr_vars[vr[k]].type != want) {
            wr_say(in, fmi2Error, "%s: no variable of this type with value reference %u; nothing set", call,
                (unsigned)vr[k]);
            return 0;
        }
    return 1;
}

/* Whether values may be set now (not after fmi2Terminate, nor in the error state) at these
 * references (all known and of the type: otherwise nothing is set). */
static int set_allowed(Instance *in, const char *call, const fmi2ValueReference vr[], size_t n, int want) {
    if (!in) return 0;
    if (!refs_ok(in, call, vr, n, want)) return 0;
    if (in->head->phase == PH_TERMINATED || in->head->phase == PH_ERROR) {
        wr_say(in, fmi2Error, "%s: not allowed after the FMU terminated or failed (fmi2Reset starts over)", call);
        return 0;
    }
    return 1;
}

static fmi2Status set_value(Instance *in, const char *call, fmi2ValueReference vr, double x, int want) {
    const WrVar *var;
    int phase = in->head->phase;
    if (vr >= (fmi2ValueReference)wr_n_vars || wr_vars[vr].type != want) {
        wr_say(in, fmi2Error, "%s: no variable of this type with value reference %u", call, (unsigned)vr);
        return fmi2Error;
    }
    var = &wr_vars[vr];
    if (var->causality == WR_OUTPUT || var->causality == WR_CALCULATED) {
        wr_say(in, fmi2Error, "`%s` is %s and cannot be set", var->name,
            var->causality == WR_OUTPUT ? "an output" : "a calculated parameter");
        return wr_failed(in);
    }
    if (phase == PH_TERMINATED || phase == PH_ERROR)
        return refuse(in, fmi2Error, "`%s` cannot be set after the FMU terminated or failed", var->name);
    if (var->causality == WR_INPUT) {
        in->values[vr] = x;
        if (in->head->mode == MODE_SAMPLE || !in->head->has_accepted) in->head->has_pending = 0;
        return fmi2OK;
    }
    if (var->kind == WR_BUILD && x != var->start && !(isnan(x) && isnan(var->start))) {
        if (var->type == WR_STRING)
            wr_say(in, fmi2Error, "parameter `%s` = \"%s\" is fixed when a standalone FMU is built (built with \"%s\"): "
                "rebuild the FMU (wheelrail build --standalone) for another value", var->name,
                var->choices[(int)x], var->choices[(int)var->start]);
        else
            wr_say(in, fmi2Error, "parameter `%s` = %.17g is fixed when a standalone FMU is built (built with %.17g): "
                "rebuild the FMU (wheelrail build --standalone) for another value", var->name, x, var->start);
        return wr_failed(in);
    }
    if (phase == PH_RUN && var->kind != WR_TUNABLE) /* as the Python FMUs: ignored, with a warning */
        return refuse(in, fmi2Warning, "`%s` is a fixed parameter: set it before initialisation ends; ignored",
                      var->name);
    if (phase == PH_RUN) { /* tunable: the new value must be valid, and applies from the next evaluation */
        double old = in->values[vr];
        WrModelArgs m;
        in->values[vr] = x;
        m = args(in);
        if (wr_fmu_model->check(&m, in->msg) != WR_OK) {
            in->values[vr] = old;
            wr_say(in, fmi2Error, "invalid parameter: %s; the previous value is kept", in->msg);
            return wr_failed(in);
        }
        in->head->has_pending = 0;
        return fmi2OK;
    }
    in->values[vr] = x;
    in->head->has_pending = 0; /* outputs read in initialisation follow the parameters */
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                   const fmi2Real value[]) {
    fmi2Status worst = fmi2OK;
    if (!set_allowed(c, "fmi2SetReal", vr, n, WR_REAL)) return fmi2Error;
    for (size_t k = 0; k < n; k++) {
        fmi2Status s = set_value(c, "fmi2SetReal", vr[k], value[k], WR_REAL);
        if (s > worst) worst = s;
    }
    return worst;
}

FMI2_Export fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                      const fmi2Integer value[]) {
    fmi2Status worst = fmi2OK;
    if (!set_allowed(c, "fmi2SetInteger", vr, n, WR_INTEGER)) return fmi2Error;
    for (size_t k = 0; k < n; k++) {
        fmi2Status s = set_value(c, "fmi2SetInteger", vr[k], (double)value[k], WR_INTEGER);
        if (s > worst) worst = s;
    }
    return worst;
}

FMI2_Export fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                      const fmi2Boolean value[]) {
    fmi2Status worst = fmi2OK;
    if (!set_allowed(c, "fmi2SetBoolean", vr, n, WR_BOOLEAN)) return fmi2Error;
    for (size_t k = 0; k < n; k++) {
        fmi2Status s = set_value(c, "fmi2SetBoolean", vr[k], value[k] ? 1.0 : 0.0, WR_BOOLEAN);
        if (s > worst) worst = s;
    }
    return worst;
}

FMI2_Export fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                     const fmi2String value[]) {
    Instance *in = c;
    fmi2Status worst = fmi2OK;
    if (!set_allowed(in, "fmi2SetString", vr, n, WR_STRING)) return fmi2Error;
    for (size_t k = 0; k < n; k++) {
        const WrVar *var = vr[k] < (fmi2ValueReference)wr_n_vars ? &wr_vars[vr[k]] : NULL;
        int j = 0;
        fmi2Status s;
        if (!var || var->type != WR_STRING) {
            wr_say(in, fmi2Error, "fmi2SetString: no String variable with value reference %u", (unsigned)vr[k]);
            return fmi2Error;
        }
        while (var->choices[j] && (!value[k] || strcmp(var->choices[j], value[k]) != 0)) j++;
        if (!var->choices[j]) {
            char allowed[WR_MSG] = "";
            for (int i = 0; var->choices[i]; i++) {
                size_t len = strlen(allowed);
                snprintf(allowed + len, sizeof allowed - len, "%s\"%s\"", i ? " | " : "", var->choices[i]);
            }
            wr_say(in, fmi2Error, "invalid parameter: `%s` must be one of %s in this standalone FMU, got \"%s\"%s",
                var->name, allowed, value[k] ? value[k] : "(null)",
                var->kind == WR_BUILD ? " (fixed when the FMU is built: rebuild it, wheelrail build --standalone)"
                                      : "");
            s = in->head->phase == PH_TERMINATED || in->head->phase == PH_ERROR ? fmi2Error : wr_failed(in);
        } else {
            s = set_value(in, "fmi2SetString", vr[k], (double)j, WR_STRING);
        }
        if (s > worst) worst = s;
    }
    return worst;
}

/* -- stepping --------------------------------------------------------------------------- */
static fmi2Status step_refused(Instance *in, fmi2Status status, double t, const char *why) {
    memcpy(in->dyn, in->backup, in->dyn_size);
    wr_say(in, status, "doStep(%.17g) refused: %s; the FMU stays at t", t, why);
    return status == fmi2Error ? wr_failed(in) : status;
}

FMI2_Export fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean new_step) {
    Instance *in = c;
    Head *hd;
    WrModelArgs m;
    double u[MAX_INPUTS];
    int code;
    const double *s;
    (void)new_step;
    if (!phase_is(in, "fmi2DoStep", PH_RUN, PH_RUN)) return fmi2Error;
    hd = in->head;
    input_values(in, u);
    for (int i = 0; i < in->n_in; i++)
        if (!isfinite(u[i]))
            return refuse(in, fmi2Discard, "doStep refused: input `%s` must be finite", wr_vars[in->in_index[i]].name);
    if (!(isfinite(h) && h > 0.0)) {
        wr_say(in, fmi2Error, "doStep refused: the step size must be finite and > 0 s, got %g", h);
        return wr_failed(in);
    }
    if (!isfinite(t) || fabs(t - hd->time) > fmax(TIME_RTOL * fmax(fabs(t), fabs(hd->time)), TIME_ATOL)) {
        wr_say(in, fmi2Error, "doStep refused: from t = %.17g s, but the FMU is at t = %.17g s (time may not go "
            "backwards or skip ahead; restore an FMU state to go back)", t, hd->time);
        return wr_failed(in);
    }
    memcpy(in->backup, in->dyn, in->dyn_size);
    m = args(in);
    if (hd->mode == MODE_STEP_END) {
        code = wr_fmu_model->advance(&m, in->accepted, u, t + h, h, in->scratch, in->msg);
        if (code != WR_OK) return step_refused(in, code == WR_REFUSED ? fmi2Discard : fmi2Error, t, in->msg);
        memcpy(in->accepted, in->scratch, sizeof(double) * (size_t)in->n_state);
    } else {
        s = current(in, &code);
        if (!s) return step_refused(in, code == WR_REFUSED ? fmi2Discard : fmi2Error, t, in->msg);
        memcpy(in->accepted, s, sizeof(double) * (size_t)in->n_state);
        hd->has_accepted = 1;
        hd->has_pending = 0;
        hd->has_step = 1;
        hd->step_t_end = t + h;
        hd->step_h = h;
    }
    s = current(in, &code);
    if (!s) return step_refused(in, code == WR_REFUSED ? fmi2Discard : fmi2Error, t, in->msg);
    wr_fmu_model->outputs(&m, s, in->out);
    for (int j = 0; j < in->n_out; j++)
        if (!isfinite(in->out[j])) return step_refused(in, fmi2Discard, t, "the outputs would not be finite");
    hd->time = t + h;
    return fmi2OK;
}
