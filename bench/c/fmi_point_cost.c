/*
 * The FMI cost of one communication point of two FMUs, side by side in C (no Python host, no
 * ctypes): set the inputs, doStep, get the outputs, timed over many points, the two FMUs
 * alternating round by round.  Built and run by bench/bench_fmi3.py (a standalone FMU in FMI 2.0
 * against the same in FMI 3.0) and bench/bench_standalone.py (a Python FMU against a standalone
 * one):
 *
 *   fmi_point_cost POINTS H SPEC SPEC
 *   SPEC (FMI 2.0):  2 LIB GUID RESOURCES IN OUT PARAMETERS
 *   SPEC (FMI 3.0):  3 LIB TOKEN RESOURCES IN NIN OUT NOUT
 *
 * IN / OUT: comma-separated value references of the Real / Float64 inputs and outputs (FMI 2.0:
 * one per contact; FMI 3.0: one per array, NIN / NOUT values in all).  PARAMETERS: "-", or
 * semicolon-separated r:VR=VALUE (Real), i:VR=VALUE (Integer), b:VR=0|1 (Boolean) and s:VR=TEXT
 * (String) start values set in initialisation mode.  Prints "us_first us_second" (best of three rounds).
 */
#define _POSIX_C_SOURCE 200809L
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

/* The start values of PARAMETERS (see the top) on an FMI 2.0 instance in initialisation mode. */
static int parameters2(void *lib, void *c, const char *text) {
    int (*set_real)(void *, const unsigned *, size_t, const double *) = need(lib, "fmi2SetReal");
    int (*set_string)(void *, const unsigned *, size_t, const char *const *) = need(lib, "fmi2SetString");
    int (*set_int)(void *, const unsigned *, size_t, const int *) = need(lib, "fmi2SetInteger");
    int (*set_bool)(void *, const unsigned *, size_t, const int *) = need(lib, "fmi2SetBoolean");
    char *copy = strdup(text), *save = NULL;
    int failed = 0;
    for (char *item = strtok_r(copy, ";", &save); item && strcmp(item, "-") != 0; item = strtok_r(NULL, ";", &save)) {
        char *eq = strchr(item, '=');
        if (!eq || item[1] != ':') {
            fprintf(stderr, "fmi_point_cost: bad parameter %s\n", item);
            failed = 1;
            break;
        }
        unsigned vr = (unsigned)strtoul(item + 2, NULL, 10);
        const char *value = eq + 1;
        double x = atof(value);
        int i = atoi(value);
        failed = item[0] == 'r' ? set_real(c, &vr, 1, &x) : item[0] == 'i' ? set_int(c, &vr, 1, &i)
                 : item[0] == 'b' ? set_bool(c, &vr, 1, &i) : set_string(c, &vr, 1, &value);
        if (failed) break;
    }
    free(copy);
    return failed;
}

typedef struct {
    int version;
    Fmu2 f2;
    Fmu3 f3;
    long k;
    double best;
} Timed;

/* One FMU from argv[0..] (its SPEC), instantiated and initialised; the number of arguments it took. */
static int open_spec(char **argv, Timed *t) {
    static Callbacks2 callbacks = {logger2, calloc, free, NULL, NULL};
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    t->version = atoi(argv[0]), t->k = 0, t->best = 1e9;
    if (t->version == 2) {
        Fmu2 f = {need(lib, "fmi2SetReal"), need(lib, "fmi2GetReal"), need(lib, "fmi2DoStep"), NULL, {0}, {0}, 0, 0};
        void *(*inst)(const char *, int, const char *, const char *, const Callbacks2 *, int, int) =
            need(lib, "fmi2Instantiate");
        int (*setup)(void *, int, double, double, int, double) = need(lib, "fmi2SetupExperiment");
        int (*enter)(void *) = need(lib, "fmi2EnterInitializationMode"), (*leave)(void *) = need(lib, "fmi2ExitInitializationMode");
        f.c = inst("cost2", 1, argv[2], argv[3], &callbacks, 0, 0);
        if (!f.c || setup(f.c, 0, 0.0, 0.0, 0, 0.0) || enter(f.c) || parameters2(lib, f.c, argv[6]) || leave(f.c)) exit(3);
        f.n_in = refs(argv[4], f.in), f.n_out = refs(argv[5], f.out);
        t->f2 = f;
        return 7;
    }
    Fmu3 f = {need(lib, "fmi3SetFloat64"), need(lib, "fmi3GetFloat64"), need(lib, "fmi3DoStep"), NULL, {0}, {0}, 0, 0, 0, 0};
    void *(*inst)(const char *, const char *, const char *, bool, bool, bool, bool, const unsigned *, size_t, void *,
                  void (*)(void *, int, const char *, const char *), void *) = need(lib, "fmi3InstantiateCoSimulation");
    int (*enter)(void *, bool, double, double, bool, double) = need(lib, "fmi3EnterInitializationMode");
    int (*leave)(void *) = need(lib, "fmi3ExitInitializationMode");
    f.c = inst("cost3", argv[2], argv[3], false, false, false, false, NULL, 0, NULL, logger3, NULL);
    if (!f.c || enter(f.c, false, 0.0, 0.0, false, 0.0) || leave(f.c)) exit(3);
    f.n_in = refs(argv[4], f.in), f.values_in = (size_t)atol(argv[5]);
    f.n_out = refs(argv[6], f.out), f.values_out = (size_t)atol(argv[7]);
    t->f3 = f;
    return 8;
}

static double run(Timed *t, long points, double h) {
    return t->version == 2 ? run2(&t->f2, points, h, &t->k) : run3(&t->f3, points, h, &t->k);
}

int main(int argc, char **argv) {
    Timed fmus[2];
    int at = 3;
    if (argc < 4) {
        fprintf(stderr, "usage: see the comment at the top of fmi_point_cost.c\n");
        return 2;
    }
    long points = atol(argv[1]);
    double h = atof(argv[2]);
    for (int i = 0; i < 2; i++) {
        if (at >= argc || (strcmp(argv[at], "2") != 0 && strcmp(argv[at], "3") != 0) ||
            at + (argv[at][0] == '2' ? 7 : 8) > argc) {
            fprintf(stderr, "usage: see the comment at the top of fmi_point_cost.c\n");
            return 2;
        }
        at += open_spec(argv + at, &fmus[i]);
    }
    for (int i = 0; i < 2; i++) run(&fmus[i], points / 10, h); /* warm-up */
    for (int round = 0; round < 3; round++)
        for (int i = 0; i < 2; i++) {
            double t = run(&fmus[i], points, h);
            fmus[i].best = t < fmus[i].best ? t : fmus[i].best;
        }
    printf("%.4f %.4f\n", 1e6 * fmus[0].best, 1e6 * fmus[1].best);
    return 0;
}
