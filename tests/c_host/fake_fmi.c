/*
 * Stand-ins for an FMU's hot FMI 2.0 and 3.0 functions, for tests/test_hot_calls.py: each
 * records the arguments it got in the record its instance points to and answers from it, so a
 * test can see that wheelrail/host/native/fmi_calls.c (and the bare prototypes) pass every
 * argument as given.  A getter's value i is vr[i] + 0.25 i + the record's offset; fmi3DoStep's
 * terminateSimulation is the record's `terminate`, lastSuccessfulTime t + h.
 */
#include <stdbool.h>

#include "fake_fmi.h"

static void take(FakeRecord *r, const unsigned *vr, size_t n, size_t n_values) {
    r->calls++;
    r->n_vr = n, r->n_values = n_values;
    for (size_t k = 0; k < n && k < 8; k++) r->vr[k] = vr[k];
}

static int put(FakeRecord *r, const double *v, size_t n) {
    for (size_t k = 0; k < n && k < 8; k++) r->values[k] = v[k];
    return r->status;
}

static int give(FakeRecord *r, double *v, size_t n) {
    for (size_t k = 0; k < n; k++) v[k] = (k < r->n_vr ? r->vr[k] : 0.0) + 0.25 * (double)k + r->offset;
    return r->status;
}

int fmi2SetReal(void *c, const unsigned *vr, size_t n, const double *v) {
    take(c, vr, n, n);
    return put(c, v, n);
}

int fmi2GetReal(void *c, const unsigned *vr, size_t n, double *v) {
    take(c, vr, n, n);
    return give(c, v, n);
}

int fmi2DoStep(void *c, double t, double h, int no_set_prior) {
    FakeRecord *r = c;
    r->calls++, r->t = t, r->h = h, r->no_set_prior = no_set_prior;
    return r->status;
}

int fmi3SetFloat64(void *c, const unsigned *vr, size_t n, const double *v, size_t n_values) {
    take(c, vr, n, n_values);
    return put(c, v, n_values);
}

int fmi3GetFloat64(void *c, const unsigned *vr, size_t n, double *v, size_t n_values) {
    take(c, vr, n, n_values);
    return give(c, v, n_values);
}

int fmi3DoStep(void *c, double t, double h, bool no_set_prior, bool *event, bool *terminate, bool *early,
               double *last) {
    FakeRecord *r = c;
    r->calls++, r->t = t, r->h = h, r->no_set_prior = no_set_prior;
    *event = false, *terminate = r->terminate != 0, *early = false, *last = t + h;
    return r->status;
}
