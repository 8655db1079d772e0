/*
 * The FMI 2.0 co-simulation layer of wheelrail's standalone FMUs: the fmi2 functions over the
 * FMI-independent core (wr_api.c, wr_state.c; semantics and statuses there and in docs/fmus.md).
 * A value reference is the row of the variable table wr_vars; fmi2Status has the values of
 * WrStatus.  Also the status functions and the functions these FMUs do not support.
 */
#include <math.h>
#include <string.h>

#include "fmi2_types.h"
#include "wr_instance.h"

#define API "fmi2"

static void emit(const Instance *in, WrStatus status, const char *category, const char *text) {
    fmi2CallbackLogger logger = (fmi2CallbackLogger)in->logger;
    logger(in->env, in->name, (fmi2Status)status, category, text);
}

/* -- instantiation ---------------------------------------------------------------------- */
FMI2_Export const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
FMI2_Export const char *fmi2GetVersion(void) { return fmi2Version; }

FMI2_Export fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                                          const fmi2CallbackFunctions *cb, fmi2Boolean visible,
                                          fmi2Boolean logging) {
    Instance probe;
    (void)visible;
    memset(&probe, 0, sizeof probe);
    probe.name = (char *)(name ? name : "?");
    probe.emit = emit;
    probe.logger = cb ? (WrFunction)cb->logger : NULL;
    probe.env = cb ? cb->componentEnvironment : NULL;
    probe.api = API;
    probe.resources = resources;
    probe.logging = logging;
    if (type != fmi2CoSimulation) {
        wr_say(&probe, WS_ERROR, "fmi2Instantiate: this FMU is for co-simulation only");
        return NULL;
    }
    if (!guid || strcmp(guid, wr_guid) != 0) {
        wr_say(&probe, WS_ERROR, "fmi2Instantiate: GUID %s does not match this FMU's %s", guid ? guid : "(null)",
            wr_guid);
        return NULL;
    }
    return wr_instantiate(&probe, "fmi2Instantiate");
}

FMI2_Export void fmi2FreeInstance(fmi2Component c) { wr_free_instance(c); }

FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    return (fmi2Status)wr_set_debug_logging(c, "fmi2SetDebugLogging", on, n, cats);
}

/* -- life cycle ------------------------------------------------------------------------- */
FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol,
                                           fmi2Real start, fmi2Boolean stop_defined, fmi2Real stop) {
    (void)tol_defined; (void)tol; (void)stop_defined; (void)stop;
    return (fmi2Status)wr_setup_experiment(c, "fmi2SetupExperiment", start);
}

FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    return (fmi2Status)wr_enter_initialization(c, "fmi2EnterInitializationMode");
}

FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    return (fmi2Status)wr_exit_initialization(c, "fmi2ExitInitializationMode");
}

FMI2_Export fmi2Status fmi2Terminate(fmi2Component c) { return (fmi2Status)wr_terminate(c, "fmi2Terminate"); }

FMI2_Export fmi2Status fmi2Reset(fmi2Component c) {
    if (!c) return fmi2Error;
    wr_reset(c);
    return fmi2OK;
}

/* -- getters ---------------------------------------------------------------------------- */
FMI2_Export fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    return (fmi2Status)wr_get_values(c, "fmi2GetReal", vr, n, value, WR_REAL);
}

static fmi2Status get_ints(Instance *in, const char *call, const fmi2ValueReference vr[], size_t n, int *value,
                           int want) {
    double x;
    if (!in || wr_get_values(in, call, vr, 0, &x, want) != WS_OK) return fmi2Error; /* the phase */
    for (size_t k = 0; k < n; k++) {
        WrStatus s = wr_get_values(in, call, vr + k, 1, &x, want);
        if (s != WS_OK) return (fmi2Status)s;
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
    if (!in || wr_get_values(in, "fmi2GetString", vr, 0, &x, WR_STRING) != WS_OK) return fmi2Error; /* the phase */
    for (size_t k = 0; k < n; k++) {
        WrStatus s = wr_get_values(in, "fmi2GetString", vr + k, 1, &x, WR_STRING);
        if (s != WS_OK) return (fmi2Status)s;
        v[k] = wr_vars[vr[k]].choices[(int)x];
    }
    return fmi2OK;
}

/* -- setters ---------------------------------------------------------------------------- */
static fmi2Status set_numbers(Instance *in, const char *call, const fmi2ValueReference vr[], size_t n,
                              const double *x, const int *ints, int want) {
    WrStatus worst = WS_OK;
    if (!wr_set_allowed(in, call, vr, n, want)) return fmi2Error;
    for (size_t k = 0; k < n; k++) {
        double value = x ? x[k] : want == WR_BOOLEAN ? (ints[k] ? 1.0 : 0.0) : (double)ints[k];
        WrStatus s = wr_set_value(in, call, vr[k], value, want);
        if (s > worst) worst = s;
    }
    return (fmi2Status)worst;
}

FMI2_Export fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                   const fmi2Real value[]) {
    return set_numbers(c, "fmi2SetReal", vr, n, value, NULL, WR_REAL);
}

FMI2_Export fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                      const fmi2Integer value[]) {
    return set_numbers(c, "fmi2SetInteger", vr, n, NULL, value, WR_INTEGER);
}

FMI2_Export fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                      const fmi2Boolean value[]) {
    return set_numbers(c, "fmi2SetBoolean", vr, n, NULL, value, WR_BOOLEAN);
}

FMI2_Export fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                     const fmi2String value[]) {
    WrStatus worst = WS_OK;
    if (!wr_set_allowed(c, "fmi2SetString", vr, n, WR_STRING)) return fmi2Error;
    for (size_t k = 0; k < n; k++) {
        WrStatus s = wr_set_string(c, "fmi2SetString", vr[k], value[k]);
        if (s > worst) worst = s;
    }
    return (fmi2Status)worst;
}

/* -- stepping --------------------------------------------------------------------------- */
FMI2_Export fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean new_step) {
    (void)new_step;
    return (fmi2Status)wr_do_step(c, "fmi2DoStep", t, h);
}

FMI2_Export fmi2Status fmi2CancelStep(fmi2Component c) {
    Instance *in = c;
    if (in) wr_say(in, WS_ERROR, "fmi2CancelStep: steps are never asynchronous here");
    return fmi2Error;
}

/* The status functions: after a step or fmi2Terminate only; what is known is the last
 * step's status (fmi2OK: steps are synchronous), the last successful time, and that the
 * FMU does not ask to terminate; anything else is fmi2Discard. */
static fmi2Status status_call(fmi2Component c, const char *call, int known) {
    Instance *in = c;
    if (!in) return fmi2Error;
    if (in->head->phase != PH_RUN && in->head->phase != PH_TERMINATED) {
        wr_say(in, WS_ERROR, "%s: only after a step or fmi2Terminate", call);
        return fmi2Error;
    }
    if (!known) wr_say(in, WS_DISCARD, "%s: no such status here", call);
    return known ? fmi2OK : fmi2Discard;
}

FMI2_Export fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) {
    fmi2Status r = status_call(c, "fmi2GetStatus", s == fmi2DoStepStatus);
    if (r == fmi2OK) *v = fmi2OK;
    return r;
}

FMI2_Export fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) {
    fmi2Status r = status_call(c, "fmi2GetRealStatus", s == fmi2LastSuccessfulTime);
    if (r == fmi2OK) *v = ((Instance *)c)->head->time;
    return r;
}

FMI2_Export fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) {
    (void)s;
    (void)v;
    return status_call(c, "fmi2GetIntegerStatus", 0);
}

FMI2_Export fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) {
    fmi2Status r = status_call(c, "fmi2GetBooleanStatus", s == fmi2Terminated);
    if (r == fmi2OK) *v = fmi2False;
    return r;
}

FMI2_Export fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) {
    (void)s;
    (void)v;
    return status_call(c, "fmi2GetStringStatus", 0);
}

FMI2_Export fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                                   const fmi2Integer order[], const fmi2Real value[]) {
    Instance *in = c;
    (void)vr; (void)n; (void)order; (void)value;
    if (in) wr_say(in, WS_ERROR, "fmi2SetRealInputDerivatives: not supported (canInterpolateInputs = false)");
    return fmi2Error;
}

FMI2_Export fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                                    const fmi2Integer order[], fmi2Real value[]) {
    Instance *in = c;
    (void)vr; (void)n; (void)order; (void)value;
    if (in) wr_say(in, WS_ERROR, "fmi2GetRealOutputDerivatives: not supported (maxOutputDerivativeOrder = 0)");
    return fmi2Error;
}

FMI2_Export fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                                    const fmi2ValueReference z[], size_t nz,
                                                    const fmi2Real du[], fmi2Real dz[]) {
    Instance *in = c;
    (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz;
    if (in) wr_say(in, WS_ERROR, "fmi2GetDirectionalDerivative: not supported (providesDirectionalDerivative = false)");
    return fmi2Error;
}

/* -- FMU state -------------------------------------------------------------------------- */
FMI2_Export fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    return (fmi2Status)wr_get_state(c, "fmi2GetFMUstate", state);
}

FMI2_Export fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    return (fmi2Status)wr_set_state(c, "fmi2SetFMUstate", state);
}

FMI2_Export fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    return (fmi2Status)wr_free_state(c, "fmi2FreeFMUstate", state);
}

FMI2_Export fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    return (fmi2Status)wr_state_size(c, "fmi2SerializedFMUstateSize", state, size);
}

FMI2_Export fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    return (fmi2Status)wr_serialize_state(c, "fmi2SerializeFMUstate", state, (unsigned char *)bytes, size);
}

FMI2_Export fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size,
                                               fmi2FMUstate *state) {
    return (fmi2Status)wr_deserialize_state(c, "fmi2DeSerializeFMUstate", (const unsigned char *)bytes, size,
                                            state);
}
