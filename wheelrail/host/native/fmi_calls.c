/*
 * The host's hot FMI calls (set the inputs, doStep, get the outputs), each made from one block
 * of its arguments that wheelrail.host.hot_calls fills once: Python then passes one pointer
 * through ctypes instead of four to eight converted arguments (a communication point costs 2-3
 * times less than through bare prototypes, bench/bench_fmi3.py).  Each function calls the
 * FMU's own function, through the address fmpy's loaded library gives, with the block's
 * arguments as they are, and returns its status.  No state: a block belongs to one FMU
 * instance and one call.
 */
#include "fmi_calls.h"

/* The library is compiled with -fvisibility=hidden (fmu_src.standalone_compile.CFLAGS): these
 * are its exports. */
#if defined(__GNUC__)
#define WR_EXPORT __attribute__((visibility("default")))
#else
#define WR_EXPORT
#endif

/* The FMI functions' types (FMI 2.0: fmi2Real = double, fmi2ValueReference = unsigned int,
 * fmi2Boolean = int; FMI 3.0: fmi3Float64 = double, fmi3ValueReference = uint32_t, fmi3Boolean
 * = bool). */
typedef int (*Set2)(void *, const unsigned *, size_t, const double *);
typedef int (*Get2)(void *, const unsigned *, size_t, double *);
typedef int (*Step2)(void *, double, double, int);
typedef int (*Set3)(void *, const unsigned *, size_t, const double *, size_t);
typedef int (*Get3)(void *, const unsigned *, size_t, double *, size_t);
typedef int (*Step3)(void *, double, double, bool, bool *, bool *, bool *, double *);

WR_EXPORT int wr_set2(const WrArrayCall *c) { return ((Set2)c->fn)(c->instance, c->vr, c->n_vr, c->values); }

WR_EXPORT int wr_get2(const WrArrayCall *c) { return ((Get2)c->fn)(c->instance, c->vr, c->n_vr, c->values); }

WR_EXPORT int wr_step2(const WrStepCall *c) { return ((Step2)c->fn)(c->instance, c->t, c->h, c->no_set_prior); }

WR_EXPORT int wr_set3(const WrArrayCall *c) {
    return ((Set3)c->fn)(c->instance, c->vr, c->n_vr, c->values, c->n_values);
}

WR_EXPORT int wr_get3(const WrArrayCall *c) {
    return ((Get3)c->fn)(c->instance, c->vr, c->n_vr, c->values, c->n_values);
}

WR_EXPORT int wr_step3(WrStepCall *c) {
    return ((Step3)c->fn)(c->instance, c->t, c->h, c->no_set_prior != 0, &c->event_handling_needed, &c->terminate,
                          &c->early_return, &c->last_successful_time);
}
