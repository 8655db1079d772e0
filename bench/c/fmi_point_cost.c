/*
 * The FMI cost of one communication point of a standalone Track.fmu or Vehicle.fmu, FMI 2.0
 * against FMI 3.0, in C (no Python, no ctypes): set the inputs, doStep, get the outputs, timed
 * over many points, the two versions alternating.  Built and run by bench/bench_fmi3.py:
 *
 *   fmi_point_cost POINTS H  LIB2 GUID2 RES2 IN2 OUT2  LIB3 TOKEN3 RES3 IN3 NIN3 OUT3 NOUT3
 *
 * IN / OUT: comma-separated value references (FMI 2.0: one per contact; FMI 3.0: one per array,
 * NIN3 / NOUT3 values in all).  Prints "fmi2_us fmi3_us" (best of three rounds).
 */
#define _POSIX_C_SOURCE 199309L
#include <dlfcn.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

typedef void (*Logger2)(void *, const char *, int, const char *, const char *, ...);
typedef struct {
    Logger2 logger;
    void *(*allocate)(size_t, size_t);
    void (*release)(void *);
    void *step_finished;
    void *env;
} Callbacks2;

static void logger2(void *env, const char *name, int status, const char *category, const char *message, ...) {
    (void)env, (void)name, (void)status, (void)category;
    fprintf(stderr, "%s\n", message);
}

static void logger3(void *env, int status, const char *category, const char *message) {
    (void)env, (void)status, (void)category;
    fprintf(stderr, "%s\n", message);
}

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static size_t refs(const char *text, unsigned *out) {
    size_t n = 0;
    for (const char *p = text; *p; n++) {
        out[n] = (unsigned)strtoul(p, (char **)&p, 10);
        if (*p == ',') p++;
    }
    return n;
}

static void *need(void *lib, const char *name) {
    void *f = lib ? dlsym(lib, name) : NULL;
    if (!f) {
        fprintf(stderr, "fmi_point_cost: no %s (%s)\n", name, dlerror());
        exit(2);
    }
    return f;
}

typedef struct {
    int (*set)(void *, const unsigned *, size_t, const double *);
    int (*get)(void *, const unsigned *, size_t, double *);
    int (*step)(void *, double, double, int);
    void *c;
    unsigned in[64], out[64];
    size_t n_in, n_out;
} Fmu2;

typedef struct {
    int (*set)(void *, const unsigned *, size_t, const double *, size_t);
    int (*get)(void *, const unsigned *, size_t, double *, size_t);
    int (*step)(void *, double, double, bool, bool *, bool *, bool *, double *);
    void *c;
    unsigned in[64], out[64];
    size_t n_in, n_out, values_in, values_out;
} Fmu3;

static double run2(Fmu2 *f, long points, double h, long *k) {
    double P[64], out[64], start = now();
    for (size_t i = 0; i < f->n_in; i++) P[i] = 1e-4;
    for (long j = 0; j < points; j++, (*k)++) {
        if (f->set(f->c, f->in, f->n_in, P) || f->step(f->c, (double)*k * h, h, 1) || f->get(f->c, f->out, f->n_out, out))
            exit(3);
    }
    return (now() - start) / (double)points;
}

static double run3(Fmu3 *f, long points, double h, long *k) {
    double P[64], out[64], last, start = now();
    bool a, b, c;
    for (size_t i = 0; i < f->values_in; i++) P[i] = 1e-4;
    for (long j = 0; j < points; j++, (*k)++) {
        if (f->set(f->c, f->in, f->n_in, P, f->values_in) || f->step(f->c, (double)*k * h, h, true, &a, &b, &c, &last) ||
            f->get(f->c, f->out, f->n_out, out, f->values_out))
            exit(3);
    }
    return (now() - start) / (double)points;
}

int main(int argc, char **argv) {
    if (argc != 15) {
        fprintf(stderr, "usage: see the comment at the top of fmi_point_cost.c\n");
        return 2;
    }
    long points = atol(argv[1]), k2 = 0, k3 = 0;
    double h = atof(argv[2]), best2 = 1e9, best3 = 1e9;
    static Callbacks2 callbacks = {logger2, calloc, free, NULL, NULL};
    void *lib2 = dlopen(argv[3], RTLD_NOW | RTLD_LOCAL), *lib3 = dlopen(argv[8], RTLD_NOW | RTLD_LOCAL);
    Fmu2 f2 = {need(lib2, "fmi2SetReal"), need(lib2, "fmi2GetReal"), need(lib2, "fmi2DoStep"), NULL, {0}, {0}, 0, 0};
    Fmu3 f3 = {need(lib3, "fmi3SetFloat64"), need(lib3, "fmi3GetFloat64"), need(lib3, "fmi3DoStep"), NULL,
               {0}, {0}, 0, 0, 0, 0};
    void *(*inst2)(const char *, int, const char *, const char *, const Callbacks2 *, int, int) =
        need(lib2, "fmi2Instantiate");
    int (*setup2)(void *, int, double, double, int, double) = need(lib2, "fmi2SetupExperiment");
    int (*enter2)(void *) = need(lib2, "fmi2EnterInitializationMode"), (*exit2)(void *) = need(lib2, "fmi2ExitInitializationMode");
    void *(*inst3)(const char *, const char *, const char *, bool, bool, bool, bool, const unsigned *, size_t, void *,
                   void (*)(void *, int, const char *, const char *), void *) = need(lib3, "fmi3InstantiateCoSimulation");
    int (*enter3)(void *, bool, double, double, bool, double) = need(lib3, "fmi3EnterInitializationMode");
    int (*exit3)(void *) = need(lib3, "fmi3ExitInitializationMode");
    f2.c = inst2("cost2", 1, argv[4], argv[5], &callbacks, 0, 0);
    f3.c = inst3("cost3", argv[9], argv[10], false, false, false, false, NULL, 0, NULL, logger3, NULL);
    if (!f2.c || !f3.c || setup2(f2.c, 0, 0.0, 0.0, 0, 0.0) || enter2(f2.c) || exit2(f2.c) ||
        enter3(f3.c, false, 0.0, 0.0, false, 0.0) || exit3(f3.c))
        return 3;
    f2.n_in = refs(argv[6], f2.in), f2.n_out = refs(argv[7], f2.out);
    f3.n_in = refs(argv[11], f3.in), f3.values_in = (size_t)atol(argv[12]);
    f3.n_out = refs(argv[13], f3.out), f3.values_out = (size_t)atol(argv[14]);
    run2(&f2, points / 10, h, &k2), run3(&f3, points / 10, h, &k3); /* warm-up */
    for (int round = 0; round < 3; round++) {
        double t2 = run2(&f2, points, h, &k2), t3 = run3(&f3, points, h, &k3);
        best2 = t2 < best2 ? t2 : best2, best3 = t3 < best3 ? t3 : best3;
    }
    printf("%.4f %.4f\n", 1e6 * best2, 1e6 * best3);
    return 0;
}
