/*
 * The instance of wheelrail's standalone FMI 2.0 layer, shared by wr_fmi2.c (life cycle,
 * values, stepping) and wr_state.c (FMU states, the status and unsupported functions).
 */
#ifndef WR_INSTANCE_H
#define WR_INSTANCE_H

#include "wr_fmu.h"

enum { PH_INSTANTIATED, PH_INIT, PH_RUN, PH_TERMINATED, PH_ERROR };
enum { MODE_SAMPLE, MODE_STEP_END };

/* Relative and absolute slack of the doStep time check (the host's round-off of t). */
#define TIME_RTOL 1e-9
#define TIME_ATOL 1e-12
#define MAX_INPUTS 32 /* fmu_variables.MAX_CONTACTS */

typedef struct {
    int phase, has_time, has_accepted, has_pending, has_step, mode;
    double time, step_t_end, step_h;
} Head;

typedef struct {
    char *name;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    int logging;
    void *work;
    int n_state, n_in, n_out;
    int in_index[MAX_INPUTS];
    int *out_index;
    size_t dyn_size;
    unsigned char *dyn, *backup; /* Head, values[n_vars], accepted[n_state], pending[n_state] */
    Head *head;
    double *values, *accepted, *pending, *scratch, *out;
    void **states;               /* the live FMU states this instance made (wr_state.c) */
    size_t n_states, cap_states;
    char msg[WR_MSG];
} Instance;

/* Log through the FMI logger (errors and warnings whatever loggingOn). */
void wr_say(Instance *in, fmi2Status status, const char *fmt, ...);
/* An error of an allowed call: the instance goes to the error state; fmi2Error. */
fmi2Status wr_failed(Instance *in);
/* Free the FMU states the host left (fmi2FreeInstance). */
void wr_free_states(Instance *in);

#endif /* WR_INSTANCE_H */
