/*
 * A timing host for bench/bench_standalone_wheelrail.py: dlopens an FMU's binary, runs one
 * instance from t = 0 for NSTEPS communication steps of STEP with nothing else in the loop
 * (no input set, no output read), REPEAT times from fmi2Reset, and prints the best wall time of
 * the stepping loop and the value of one Real output at the end:
 *
 *   time_host BINARY MODEL_IDENTIFIER GUID RESOURCE_URI STEP NSTEPS REPEAT OUTPUT_VR
 *
 * prints "ms=<best ms> out=<value>".  Exit 0 when every call returned fmi2OK.  C99 + POSIX.
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

typedef void *fmi2Component;
typedef unsigned int fmi2ValueReference;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef struct {
    void (*logger)(void *, const char *, fmi2Status, const char *, const char *, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(void *, fmi2Status);
    void *componentEnvironment;
} Callbacks;

static void logger(void *env, const char *name, fmi2Status status, const char *category, const char *msg, ...) {
    (void)env;
    fprintf(stderr, "[%s] %d %s: %s\n", name, (int)status, category, msg);
}

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

#define CALL(x) do { if ((x) != fmi2OK) { fprintf(stderr, "failed: %s\n", #x); return 1; } } while (0)

int main(int argc, char **argv) {
    if (argc != 9) {
        fprintf(stderr, "usage: time_host BINARY MODEL_IDENTIFIER GUID RESOURCE_URI STEP NSTEPS REPEAT OUTPUT_VR\n");
        return 2;
    }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "%s\n", dlerror()); return 2; }
    fmi2Component (*instantiate)(const char *, int, const char *, const char *, const Callbacks *, int, int);
    fmi2Status (*setup)(fmi2Component, int, double, double, int, double);
    fmi2Status (*enter)(fmi2Component), (*leave)(fmi2Component), (*reset)(fmi2Component), (*terminate)(fmi2Component);
    fmi2Status (*step)(fmi2Component, double, double, int);
    fmi2Status (*get)(fmi2Component, const fmi2ValueReference *, size_t, double *);
    void (*release)(fmi2Component);
    *(void **)&instantiate = dlsym(lib, "fmi2Instantiate");
    *(void **)&setup = dlsym(lib, "fmi2SetupExperiment");
    *(void **)&enter = dlsym(lib, "fmi2EnterInitializationMode");
    *(void **)&leave = dlsym(lib, "fmi2ExitInitializationMode");
    *(void **)&reset = dlsym(lib, "fmi2Reset");
    *(void **)&terminate = dlsym(lib, "fmi2Terminate");
    *(void **)&step = dlsym(lib, "fmi2DoStep");
    *(void **)&get = dlsym(lib, "fmi2GetReal");
    *(void **)&release = dlsym(lib, "fmi2FreeInstance");
    if (!instantiate || !setup || !enter || !leave || !reset || !terminate || !step || !get || !release) {
        fprintf(stderr, "missing FMI functions\n");
        return 2;
    }
    double h = atof(argv[5]), best = 1e300, value = 0.0;
    long n = atol(argv[6]), repeat = atol(argv[7]);
    fmi2ValueReference vr = (fmi2ValueReference)atol(argv[8]);
    Callbacks cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = instantiate("time_host", 1, argv[3], argv[4], &cb, 0, 0);
    if (!c) return 1;
    for (long r = 0; r < repeat; r++) {
        if (r > 0) CALL(reset(c));
        CALL(setup(c, 0, 0.0, 0.0, 0, 0.0));
        CALL(enter(c));
        CALL(leave(c));
        double t0 = now();
        for (long k = 0; k < n; k++) CALL(step(c, (double)k * h, h, 1));
        double dt = now() - t0;
        if (dt < best) best = dt;
        CALL(get(c, &vr, 1, &value));
        CALL(terminate(c));
    }
    release(c);
    printf("ms=%.6f out=%.17g\n", 1e3 * best, value);
    return 0;
}
