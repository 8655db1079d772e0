/*
 * The instance of wheelrail's standalone FMUs and the FMI-independent core over it: life
 * cycle, values, stepping (wr_api.c) and FMU states (wr_state.c).  The FMI API layers,
 * wr_fmi2.c (FMI 2.0) and wr_fmi3.c (FMI 3.0), are thin wrappers that map their calls,
 * types and value references onto these functions.
 */
#ifndef WR_INSTANCE_H
#define WR_INSTANCE_H

#include "wr_fmu.h"

enum { PH_INSTANTIATED, PH_INIT, PH_RUN, PH_TERMINATED, PH_ERROR, PH_CONFIG };
enum { MODE_SAMPLE, MODE_STEP_END };

/* A call's status.  The values are those of fmi2Status and fmi3Status (OK 0, Warning 1,
 * Discard 2, Error 3: the same in both standards), so each layer returns them as its own. */
typedef enum { WS_OK, WS_WARNING, WS_DISCARD, WS_ERROR } WrStatus;

/* Relative and absolute slack of the doStep time check (the host's round-off of t). */
#define TIME_RTOL 1e-9
#define TIME_ATOL 1e-12
#define MAX_INPUTS 32 /* fmu_variables.MAX_CONTACTS */

typedef struct {
    int phase, has_time, has_accepted, has_pending, has_step, mode;
    double time, step_t_end, step_h;
} Head;

typedef struct Instance Instance;
/* The API layer's call of the host's logger with one finished message. */
typedef void (*WrEmit)(const Instance *in, WrStatus status, const char *category, const char *text);
typedef void (*WrFunction)(void); /* the host's logger, cast back to its own type by emit */

struct Instance {
    char *name;
    WrEmit emit;
    WrFunction logger;
    void *env;
    const char *api; /* "fmi2" | "fmi3": the prefix of the FMI calls that messages name */
    const char *resources; /* the FMI resource location (a file: URI or a path), during instantiation only */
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
    void *layer;                 /* the API layer's own buffers (wr_fmi3.c), freed with the instance */
    char msg[WR_MSG];
};

/* Log through the FMI logger (errors and warnings whatever loggingOn). */
void wr_say(const Instance *in, WrStatus status, const char *fmt, ...);
/* An error of an allowed call: the instance goes to the error state; WS_ERROR. */
WrStatus wr_failed(Instance *in);

/* -- life cycle (wr_api.c); `call` is the FMI function's name, for messages ---------------- */
/* A new instance like `probe` (name, emit, logger, env, api, logging); NULL, logged, if out of memory. */
Instance *wr_instantiate(const Instance *probe, const char *call);
void wr_free_instance(Instance *in);
WrStatus wr_set_debug_logging(Instance *in, const char *call, int on, size_t n, const char *const cats[]);
/* Whether the phase is a or b (else logged). */
int wr_phase_is(Instance *in, const char *call, int a, int b);
WrStatus wr_setup_experiment(Instance *in, const char *call, double start);
WrStatus wr_enter_initialization(Instance *in, const char *call);
WrStatus wr_exit_initialization(Instance *in, const char *call);
WrStatus wr_terminate(Instance *in, const char *call);
void wr_reset(Instance *in);

/* -- values, by row of wr_vars (the FMI 2.0 value reference) ------------------------------ */
/* rows[0..n-1] of type `want` into out (outputs computed at the current point; NaN if none). */
WrStatus wr_get_values(Instance *in, const char *call, const unsigned rows[], size_t n, double *out, int want);
/* Where the value of a known row is: its index among the instance's outputs (>= 0), or
 * -1 - row (a value the instance holds: a parameter or an input). */
int wr_slot(const Instance *in, unsigned row);
/* wr_get_values of rows already checked, by their slots (wr_slot): a layer that checks a
 * call's references once (FMI 3.0's memos) reads them so. */
WrStatus wr_get_slots(Instance *in, const char *call, const int slots[], size_t n, double *out);
/* Whether values may be set now at these rows (all known and of the type: otherwise nothing is set). */
int wr_set_allowed(Instance *in, const char *call, const unsigned rows[], size_t n, int want);
WrStatus wr_set_value(Instance *in, const char *call, unsigned row, double x, int want);
/* A String row by its value (one of the row's choices). */
WrStatus wr_set_string(Instance *in, const char *call, unsigned row, const char *value);

/* -- stepping: from t (the FMU's time) by h ----------------------------------------------- */
WrStatus wr_do_step(Instance *in, const char *call, double t, double h);

/* -- FMU states (wr_state.c) -------------------------------------------------------------- */
WrStatus wr_get_state(Instance *in, const char *call, void **state);
WrStatus wr_set_state(Instance *in, const char *call, void *state);
WrStatus wr_free_state(Instance *in, const char *call, void **state);
WrStatus wr_state_size(Instance *in, const char *call, void *state, size_t *size);
WrStatus wr_serialize_state(Instance *in, const char *call, void *state, unsigned char *bytes, size_t size);
WrStatus wr_deserialize_state(Instance *in, const char *call, const unsigned char *bytes, size_t size,
                              void **state);
/* Free the FMU states the host left (FreeInstance). */
void wr_free_states(Instance *in);

#endif /* WR_INSTANCE_H */
