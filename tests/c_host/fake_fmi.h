/* The record a fake FMI instance points to (fake_fmi.c). */
#ifndef FAKE_FMI_H
#define FAKE_FMI_H

#include <stddef.h>

typedef struct {
    int status, terminate;  /* what the calls return; fmi3DoStep's terminateSimulation */
    int calls, no_set_prior;
    unsigned vr[8];
    size_t n_vr, n_values;
    double values[8], t, h, offset;
} FakeRecord;

int fmi2SetReal(void *c, const unsigned *vr, size_t n, const double *v);
int fmi2GetReal(void *c, const unsigned *vr, size_t n, double *v);
int fmi2DoStep(void *c, double t, double h, int no_set_prior);
int fmi3SetFloat64(void *c, const unsigned *vr, size_t n, const double *v, size_t n_values);
int fmi3GetFloat64(void *c, const unsigned *vr, size_t n, double *v, size_t n_values);
int fmi3DoStep(void *c, double t, double h, _Bool no_set_prior, _Bool *event, _Bool *terminate, _Bool *early,
               double *last);

#endif /* FAKE_FMI_H */
