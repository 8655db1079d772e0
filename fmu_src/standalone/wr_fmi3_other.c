/*
 * The FMI 3.0 functions wheelrail's standalone co-simulation FMUs do not support (no model
 * exchange or scheduled execution, no event mode, clocks, Binary variables, derivatives or
 * per-element dependencies): each is present, as the standard asks, and answers fmi3Error
 * (NULL for the other instantiations) with a log message.
 */
#include "wr_fmi3.h"
#include "wr_instance.h"

fmi3Status wr3_unsupported(fmi3Instance c, const char *call, const char *why) {
    Instance *in = c;
    if (in) wr_say(in, WS_ERROR, "%s: not supported (%s)", call, why);
    return fmi3Error;
}

FMI3_Export fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String resources,
                                                      fmi3Boolean visible, fmi3Boolean logging,
                                                      fmi3InstanceEnvironment env, fmi3LogMessageCallback log) {
    (void)name; (void)token; (void)resources; (void)visible; (void)logging;
    if (log) log(env, fmi3Error, "logStatusError", "fmi3InstantiateModelExchange: this FMU is for co-simulation only");
    return NULL;
}

FMI3_Export fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible, fmi3Boolean logging,
    fmi3InstanceEnvironment env, fmi3LogMessageCallback log, fmi3ClockUpdateCallback clock,
    fmi3LockPreemptionCallback lock, fmi3UnlockPreemptionCallback unlock) {
    (void)name; (void)token; (void)resources; (void)visible; (void)logging; (void)clock; (void)lock; (void)unlock;
    if (log)
        log(env, fmi3Error, "logStatusError", "fmi3InstantiateScheduledExecution: this FMU is for co-simulation only");
    return NULL;
}

FMI3_Export fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t n, size_t sizes[],
                                     fmi3Binary v[], size_t n_values) {
    (void)vr; (void)n; (void)sizes; (void)v; (void)n_values;
    return wr3_unsupported(c, "fmi3GetBinary", "no Binary variables");
}

FMI3_Export fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const size_t sizes[],
                                     const fmi3Binary v[], size_t n_values) {
    (void)vr; (void)n; (void)sizes; (void)v; (void)n_values;
    return wr3_unsupported(c, "fmi3SetBinary", "no Binary variables");
}

FMI3_Export fmi3Status fmi3GetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Clock v[]) {
    (void)vr; (void)n; (void)v;
    return wr3_unsupported(c, "fmi3GetClock", "no clocks");
}

FMI3_Export fmi3Status fmi3SetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Clock v[]) {
    (void)vr; (void)n; (void)v;
    return wr3_unsupported(c, "fmi3SetClock", "no clocks");
}

FMI3_Export fmi3Status fmi3EnterStepMode(fmi3Instance c) {
    return wr3_unsupported(c, "fmi3EnterStepMode", "no event mode; the FMU is in step mode after initialisation");
}

FMI3_Export fmi3Status fmi3EnterEventMode(fmi3Instance c) {
    return wr3_unsupported(c, "fmi3EnterEventMode", "hasEventMode = false");
}

FMI3_Export fmi3Status fmi3GetOutputDerivatives(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                                const fmi3Int32 orders[], fmi3Float64 v[], size_t n_values) {
    (void)vr; (void)n; (void)orders; (void)v; (void)n_values;
    return wr3_unsupported(c, "fmi3GetOutputDerivatives", "maxOutputDerivativeOrder = 0");
}

FMI3_Export fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance c, fmi3ValueReference vr, size_t *n) {
    (void)vr; (void)n;
    return wr3_unsupported(c, "fmi3GetNumberOfVariableDependencies", "providesPerElementDependencies = false");
}

FMI3_Export fmi3Status fmi3GetVariableDependencies(fmi3Instance c, fmi3ValueReference dependent,
                                                   size_t element_of_dependent[], fmi3ValueReference independents[],
                                                   size_t element_of_independents[], fmi3DependencyKind kinds[],
                                                   size_t n) {
    (void)dependent; (void)element_of_dependent; (void)independents; (void)element_of_independents; (void)kinds;
    (void)n;
    return wr3_unsupported(c, "fmi3GetVariableDependencies", "providesPerElementDependencies = false");
}

FMI3_Export fmi3Status fmi3GetDirectionalDerivative(fmi3Instance c, const fmi3ValueReference unknowns[],
                                                    size_t n_unknowns, const fmi3ValueReference knowns[],
                                                    size_t n_knowns, const fmi3Float64 seed[], size_t n_seed,
                                                    fmi3Float64 sensitivity[], size_t n_sensitivity) {
    (void)unknowns; (void)n_unknowns; (void)knowns; (void)n_knowns; (void)seed; (void)n_seed; (void)sensitivity;
    (void)n_sensitivity;
    return wr3_unsupported(c, "fmi3GetDirectionalDerivative", "providesDirectionalDerivatives = false");
}

FMI3_Export fmi3Status fmi3GetAdjointDerivative(fmi3Instance c, const fmi3ValueReference unknowns[],
                                                size_t n_unknowns, const fmi3ValueReference knowns[],
                                                size_t n_knowns, const fmi3Float64 seed[], size_t n_seed,
                                                fmi3Float64 sensitivity[], size_t n_sensitivity) {
    (void)unknowns; (void)n_unknowns; (void)knowns; (void)n_knowns; (void)seed; (void)n_seed; (void)sensitivity;
    (void)n_sensitivity;
    return wr3_unsupported(c, "fmi3GetAdjointDerivative", "providesAdjointDerivatives = false");
}

FMI3_Export fmi3Status fmi3GetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                              fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[]) {
    (void)vr; (void)n; (void)intervals; (void)qualifiers;
    return wr3_unsupported(c, "fmi3GetIntervalDecimal", "no clocks");
}

FMI3_Export fmi3Status fmi3GetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                               fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                               fmi3IntervalQualifier qualifiers[]) {
    (void)vr; (void)n; (void)counters; (void)resolutions; (void)qualifiers;
    return wr3_unsupported(c, "fmi3GetIntervalFraction", "no clocks");
}

FMI3_Export fmi3Status fmi3GetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                           fmi3Float64 shifts[]) {
    (void)vr; (void)n; (void)shifts;
    return wr3_unsupported(c, "fmi3GetShiftDecimal", "no clocks");
}

FMI3_Export fmi3Status fmi3GetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                            fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
    (void)vr; (void)n; (void)counters; (void)resolutions;
    return wr3_unsupported(c, "fmi3GetShiftFraction", "no clocks");
}

FMI3_Export fmi3Status fmi3SetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                              const fmi3Float64 intervals[]) {
    (void)vr; (void)n; (void)intervals;
    return wr3_unsupported(c, "fmi3SetIntervalDecimal", "no clocks");
}

FMI3_Export fmi3Status fmi3SetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                               const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)vr; (void)n; (void)counters; (void)resolutions;
    return wr3_unsupported(c, "fmi3SetIntervalFraction", "no clocks");
}

FMI3_Export fmi3Status fmi3SetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                           const fmi3Float64 shifts[]) {
    (void)vr; (void)n; (void)shifts;
    return wr3_unsupported(c, "fmi3SetShiftDecimal", "no clocks");
}

FMI3_Export fmi3Status fmi3SetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                            const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)vr; (void)n; (void)counters; (void)resolutions;
    return wr3_unsupported(c, "fmi3SetShiftFraction", "no clocks");
}

FMI3_Export fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance c) {
    return wr3_unsupported(c, "fmi3EvaluateDiscreteStates", "providesEvaluateDiscreteStates = false");
}

FMI3_Export fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *discrete_states_need_update,
                                                fmi3Boolean *terminate, fmi3Boolean *nominals_changed,
                                                fmi3Boolean *values_changed, fmi3Boolean *next_event_time_defined,
                                                fmi3Float64 *next_event_time) {
    (void)discrete_states_need_update; (void)terminate; (void)nominals_changed; (void)values_changed;
    (void)next_event_time_defined; (void)next_event_time;
    return wr3_unsupported(c, "fmi3UpdateDiscreteStates", "hasEventMode = false");
}

/* -- model exchange and scheduled execution: not these FMUs' interfaces ------------------- */
FMI3_Export fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) {
    return wr3_unsupported(c, "fmi3EnterContinuousTimeMode", "co-simulation only");
}

FMI3_Export fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean no_set_state_prior,
                                                   fmi3Boolean *enter_event_mode, fmi3Boolean *terminate) {
    (void)no_set_state_prior; (void)enter_event_mode; (void)terminate;
    return wr3_unsupported(c, "fmi3CompletedIntegratorStep", "co-simulation only");
}

FMI3_Export fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 time) {
    (void)time;
    return wr3_unsupported(c, "fmi3SetTime", "co-simulation only");
}

FMI3_Export fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 states[], size_t n) {
    (void)states; (void)n;
    return wr3_unsupported(c, "fmi3SetContinuousStates", "co-simulation only");
}

FMI3_Export fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 derivatives[], size_t n) {
    (void)derivatives; (void)n;
    return wr3_unsupported(c, "fmi3GetContinuousStateDerivatives", "co-simulation only");
}

FMI3_Export fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 indicators[], size_t n) {
    (void)indicators; (void)n;
    return wr3_unsupported(c, "fmi3GetEventIndicators", "co-simulation only");
}

FMI3_Export fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 states[], size_t n) {
    (void)states; (void)n;
    return wr3_unsupported(c, "fmi3GetContinuousStates", "co-simulation only");
}

FMI3_Export fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 nominals[], size_t n) {
    (void)nominals; (void)n;
    return wr3_unsupported(c, "fmi3GetNominalsOfContinuousStates", "co-simulation only");
}

FMI3_Export fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *n) {
    (void)n;
    return wr3_unsupported(c, "fmi3GetNumberOfEventIndicators", "co-simulation only");
}

FMI3_Export fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *n) {
    (void)n;
    return wr3_unsupported(c, "fmi3GetNumberOfContinuousStates", "co-simulation only");
}

FMI3_Export fmi3Status fmi3ActivateModelPartition(fmi3Instance c, fmi3ValueReference clock, fmi3Float64 time) {
    (void)clock; (void)time;
    return wr3_unsupported(c, "fmi3ActivateModelPartition", "co-simulation only");
}
