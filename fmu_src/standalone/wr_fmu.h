/*
 * wheelrail standalone FMUs: what the FMI-independent core (wr_api.c, wr_state.c) and a
 * model (wr_track.c, wr_vehicle.c) share.  The variable table and the model's data are
 * generated at build time (wr_data.c, by fmu_src/standalone_build.py).  The FMI API layers
 * over the core, wr_fmi2.c (FMI 2.0) and wr_fmi3.c (FMI 3.0), take their types from the
 * native layer's declaration headers, fmi2_types.h and fmi3_types.h.  C99 and libm only.
 */
#ifndef WR_FMU_H
#define WR_FMU_H

#include <stddef.h>

enum { WR_REAL, WR_INTEGER, WR_BOOLEAN, WR_STRING };          /* FMI type of a variable */
enum { WR_PARAMETER, WR_INPUT, WR_OUTPUT, WR_CALCULATED };     /* causality */
/* What may be done with a parameter: set before initialisation ends (FREE), not changed from
 * the build's value at all (BUILD: it would need Python to recompute, so: rebuild), or set
 * also between steps (TUNABLE). */
enum { WR_FREE, WR_BUILD, WR_TUNABLE };

typedef struct {
    const char *name;
    int type;
    int causality;
    int kind;                     /* parameters: WR_FREE | WR_BUILD | WR_TUNABLE */
    double start;                 /* a String's start is its index in choices */
    const char *const *choices;   /* String: the accepted values, NULL-terminated */
} WrVar;

/* Size of the message buffer a model writes its refusals into. */
#define WR_MSG 512

/* A model's status: OK, a step refused that can be retried (fmi2Discard / fmi3Discard), an error. */
enum { WR_OK = 0, WR_REFUSED = 1, WR_FAILED = 2 };

/* Current values of every variable by table index (Integer, Boolean and String choice
 * indices as doubles), and per model its work data (caches). */
typedef struct {
    const double *values;
    void *work;
} WrModelArgs;

typedef struct {
    int (*state_size)(void);   /* doubles in one model state */
    /* the work data (caches, read-only data), its parameters looked up in the table vars[n_vars]
     * (the FMU's, or inside WheelRail.fmu the component's), its files in the FMI resource
     * location `resources` (may be NULL); NULL: out of memory, or msg says why */
    void *(*create)(const WrVar *vars, int n_vars, const char *resources, char *msg);
    void (*destroy)(void *work);
    /* 0, or WR_FAILED with msg naming the invalid parameter */
    int (*check)(const WrModelArgs *m, char *msg);
    /* the state at the start for input u */
    int (*initial)(const WrModelArgs *m, const double *u, double *s, char *msg);
    /* the state at t_end = t0 + h from s0, input u_end at the step end */
    int (*advance)(const WrModelArgs *m, const double *s0, const double *u_end, double t_end, double h,
                   double *s1, char *msg);
    /* the output values, in table order of the outputs */
    void (*outputs)(const WrModelArgs *m, const double *s, double *out);
} WrModel;

/* Generated per FMU (wr_data.c, wr_guid.c): its variables and its model, one of
 * wr_track_model (wr_track.c), wr_vehicle_model (wr_vehicle.c), wr_coupled_model (wr_coupled.c). */
extern const WrVar wr_vars[];
extern const int wr_n_vars;
extern const char wr_guid[];
extern const WrModel *const wr_fmu_model;
extern const WrModel wr_track_model, wr_vehicle_model, wr_coupled_model;

/* The index of variable `name` in the table vars[n], or -1. */
int wr_index_in(const WrVar *vars, int n, const char *name);
/* The index of variable `name` in the FMU's table, or -1. */
int wr_index(const char *name);

#endif /* WR_FMU_H */
