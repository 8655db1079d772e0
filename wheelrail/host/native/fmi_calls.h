/*
 * The argument blocks of the host's hot FMI calls (fmi_calls.c) and their functions; the
 * layouts are those of wheelrail.host.hot_calls' ctypes Structures.
 */
#ifndef WR_FMI_CALLS_H
#define WR_FMI_CALLS_H

#include <stdbool.h>
#include <stddef.h>

/* An FMI function, cast back to its own type before the call. */
typedef void (*WrFmiFunction)(void);

/* fmi2SetReal / fmi2GetReal (n_values unused), fmi3SetFloat64 / fmi3GetFloat64. */
typedef struct {
    WrFmiFunction fn;
    void *instance;
    const unsigned *vr;
    size_t n_vr;
    double *values;
    size_t n_values;
} WrArrayCall;

/* fmi2DoStep (noSetFMUStatePriorToCurrentPoint: fmi2True) / fmi3DoStep and its out-arguments. */
typedef struct {
    WrFmiFunction fn;
    void *instance;
    double t, h;
    int no_set_prior;
    bool event_handling_needed, terminate, early_return;
    double last_successful_time;
} WrStepCall;

int wr_set2(const WrArrayCall *c);
int wr_get2(const WrArrayCall *c);
int wr_step2(const WrStepCall *c);
int wr_set3(const WrArrayCall *c);
int wr_get3(const WrArrayCall *c);
int wr_step3(WrStepCall *c);

#endif /* WR_FMI_CALLS_H */
