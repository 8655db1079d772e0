/*
 * A C co-simulation master for the standalone Track.fmu + Vehicle.fmu pair, used by
 * tests/test_standalone_fmus.py.  It dlopens both FMU binaries (no Python anywhere in the
 * process), solves the wheel-rail loop of the n contacts at every communication point (Newton
 * on the contact forces P with a finite-difference Jacobian; one contact: the secant; both
 * FMUs in input_mode "sample", outputs depending directly on inputs), steps both, and writes
 * "k t P_1 w0_1 u_rail_1 ... P_n w0_n u_rail_n" lines (%.17g) to OUT_FILE.
 *
 *   pair_host TRACK_SO TRACK_GUID VEHICLE_SO VEHICLE_GUID STEP NSTEPS OUT_FILE
 *             TRACK_VRS(P[1..n],w0[1..n],u_rail[1..n]) VEHICLE_VRS(u_rail[1..n],P[1..n])
 *             [t|v:r|i|s:VR=VALUE]...
 *
 * Half-way it saves both FMUs' states, serialises and deserialises them, runs 10 steps,
 * restores and runs them again, and checks that the two continuations are bit for bit the
 * same ("state round trip ok" on stdout).  At the end: fmi2Terminate, fmi2Reset, free.
 * Exit code 0 when every FMI call returned fmi2OK, 1 otherwise.
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *fmi2Component;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef int fmi2Status;
typedef struct {
    void (*logger)(void *, const char *, int, const char *, const char *, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(void *, int);
    void *componentEnvironment;
} Callbacks;

typedef struct {
    void *lib;
    fmi2Component c;
    fmi2Component (*instantiate)(const char *, int, const char *, const char *, const Callbacks *, int, int);
    fmi2Status (*setup)(fmi2Component, int, double, double, int, double);
    fmi2Status (*enter)(fmi2Component);
    fmi2Status (*exit_init)(fmi2Component);
    fmi2Status (*terminate)(fmi2Component);
    fmi2Status (*reset)(fmi2Component);
    void (*free_instance)(fmi2Component);
    fmi2Status (*set_real)(fmi2Component, const fmi2ValueReference *, size_t, const double *);
    fmi2Status (*get_real)(fmi2Component, const fmi2ValueReference *, size_t, double *);
    fmi2Status (*set_integer)(fmi2Component, const fmi2ValueReference *, size_t, const int *);
    fmi2Status (*set_string)(fmi2Component, const fmi2ValueReference *, size_t, const char *const *);
    fmi2Status (*do_step)(fmi2Component, double, double, int);
    fmi2Status (*get_state)(fmi2Component, fmi2FMUstate *);
    fmi2Status (*set_state)(fmi2Component, fmi2FMUstate);
    fmi2Status (*free_state)(fmi2Component, fmi2FMUstate *);
    fmi2Status (*state_size)(fmi2Component, fmi2FMUstate, size_t *);
    fmi2Status (*serialize)(fmi2Component, fmi2FMUstate, char *, size_t);
    fmi2Status (*deserialize)(fmi2Component, const char *, size_t, fmi2FMUstate *);
} Fmu;

static int failures = 0;

static void logger(void *env, const char *name, int status, const char *category, const char *message, ...) {
    (void)env;
    fprintf(stderr, "[%s] status=%d %s: %s\n", name ? name : "?", status, category ? category : "",
            message ? message : "");
}

static void check(const char *what, fmi2Status s) {
    if (s != 0) {
        fprintf(stderr, "pair_host: %s returned %d\n", what, s);
        failures++;
    }
}

static void *sym(void *lib, const char *name) {
    void *p = dlsym(lib, name);
    if (!p) {
        fprintf(stderr, "pair_host: missing %s\n", name);
        exit(2);
    }
    return p;
}

#define LOAD(f, field, name) (*(void **)(&(f)->field) = sym((f)->lib, name))

static void load(Fmu *f, const char *path) {
    f->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!f->lib) {
        fprintf(stderr, "pair_host: dlopen %s: %s\n", path, dlerror());
        exit(2);
    }
    LOAD(f, instantiate, "fmi2Instantiate"); LOAD(f, setup, "fmi2SetupExperiment");
    LOAD(f, enter, "fmi2EnterInitializationMode"); LOAD(f, exit_init, "fmi2ExitInitializationMode");
    LOAD(f, terminate, "fmi2Terminate"); LOAD(f, reset, "fmi2Reset"); LOAD(f, free_instance, "fmi2FreeInstance");
    LOAD(f, set_real, "fmi2SetReal"); LOAD(f, get_real, "fmi2GetReal"); LOAD(f, set_integer, "fmi2SetInteger");
    LOAD(f, set_string, "fmi2SetString"); LOAD(f, do_step, "fmi2DoStep"); LOAD(f, get_state, "fmi2GetFMUstate");
    LOAD(f, set_state, "fmi2SetFMUstate"); LOAD(f, free_state, "fmi2FreeFMUstate");
    LOAD(f, state_size, "fmi2SerializedFMUstateSize"); LOAD(f, serialize, "fmi2SerializeFMUstate");
    LOAD(f, deserialize, "fmi2DeSerializeFMUstate");
}

/* The comma-separated value references of text (at most max); how many. */
static int parse_vrs(const char *text, fmi2ValueReference *vr, int max) {
    char *copy = strdup(text), *tok = strtok(copy, ",");
    int i = 0;
    for (; i < max && tok; i++, tok = strtok(NULL, ",")) vr[i] = (fmi2ValueReference)strtoul(tok, NULL, 10);
    free(copy);
    return i;
}

/* A state saved, serialised and deserialised: the copy that comes back. */
static fmi2FMUstate save(Fmu *f) {
    fmi2FMUstate s = NULL, back = NULL;
    size_t size = 0;
    check("fmi2GetFMUstate", f->get_state(f->c, &s));
    check("fmi2SerializedFMUstateSize", f->state_size(f->c, s, &size));
    char *bytes = malloc(size);
    check("fmi2SerializeFMUstate", f->serialize(f->c, s, bytes, size));
    check("fmi2DeSerializeFMUstate", f->deserialize(f->c, bytes, size, &back));
    check("fmi2FreeFMUstate", f->free_state(f->c, &s));
    free(bytes);
    return back;
}

#define MAX_N 32 /* contacts */

typedef struct {
    Fmu *track, *vehicle;
    int n;
    fmi2ValueReference tvr[3 * MAX_N], vvr[2 * MAX_N]; /* track P, w0, u_rail; vehicle u_rail, P */
    double P[MAX_N];
} Pair;

/* F(P) = P_vehicle(u_rail(P)) - P: the loop's residual; y = the track's w0 and u_rail. */
static void residual(Pair *p, const double *P, double *F, double *y) {
    int n = p->n;
    double Pv[MAX_N];
    check("fmi2SetReal", p->track->set_real(p->track->c, p->tvr, (size_t)n, P));
    check("fmi2GetReal", p->track->get_real(p->track->c, p->tvr + n, (size_t)(2 * n), y));
    check("fmi2SetReal", p->vehicle->set_real(p->vehicle->c, p->vvr, (size_t)n, y + n));
    check("fmi2GetReal", p->vehicle->get_real(p->vehicle->c, p->vvr + n, (size_t)n, Pv));
    for (int i = 0; i < n; i++) F[i] = Pv[i] - P[i];
}

static int converged(const double *F, const double *P, int n) {
    for (int i = 0; i < n; i++)
        if (fabs(F[i]) > 1e-12 * fmax(fabs(P[i]), 1.0)) return 0;
    return 1;
}

/* x with J x = b (n x n, partial pivoting; J and b overwritten); 0 if singular. */
static int gauss(double *J, double *b, int n) {
    for (int k = 0; k < n; k++) {
        int q = k;
        for (int i = k + 1; i < n; i++)
            if (fabs(J[i * n + k]) > fabs(J[q * n + k])) q = i;
        if (J[q * n + k] == 0.0) return 0;
        for (int j = 0; j < n; j++) {
            double t = J[k * n + j]; J[k * n + j] = J[q * n + j]; J[q * n + j] = t;
        }
        double t = b[k]; b[k] = b[q]; b[q] = t;
        for (int i = k + 1; i < n; i++) {
            double f = J[i * n + k] / J[k * n + k];
            for (int j = k; j < n; j++) J[i * n + j] -= f * J[k * n + j];
            b[i] -= f * b[k];
        }
    }
    for (int k = n - 1; k >= 0; k--) {
        for (int j = k + 1; j < n; j++) b[k] -= J[k * n + j] * b[j];
        b[k] /= J[k * n + k];
    }
    return 1;
}

/* Solve F(P) = 0 at the current point (Newton, forward differences of 1e-6 relative; the
 * loop's map is piecewise smooth), leaving both FMUs' inputs consistent with the solution. */
static void solve(Pair *p, double *y) {
    int n = p->n;
    double F[MAX_N], Fd[MAX_N], Pd[MAX_N], J[MAX_N * MAX_N];
    residual(p, p->P, F, y);
    for (int it = 0; it < 50 && !converged(F, p->P, n); it++) {
        for (int j = 0; j < n; j++) {
            double dP = 1e-6 * fmax(fabs(p->P[j]), 1.0);
            memcpy(Pd, p->P, sizeof(double) * (size_t)n);
            Pd[j] += dP;
            residual(p, Pd, Fd, y);
            for (int i = 0; i < n; i++) J[i * n + j] = (Fd[i] - F[i]) / dP;
        }
        for (int i = 0; i < n; i++) Fd[i] = -F[i];
        if (!gauss(J, Fd, n)) break;
        for (int i = 0; i < n; i++) p->P[i] += Fd[i];
        residual(p, p->P, F, y);
    }
}

static void step(Pair *p, double t, double h) {
    check("fmi2DoStep", p->track->do_step(p->track->c, t, h, 1));
    check("fmi2DoStep", p->vehicle->do_step(p->vehicle->c, t, h, 1));
}

int main(int argc, char **argv) {
    if (argc < 10) {
        fprintf(stderr, "usage: pair_host TRACK_SO TRACK_GUID VEHICLE_SO VEHICLE_GUID STEP NSTEPS OUT TVRS VVRS ...\n");
        return 2;
    }
    Fmu track, vehicle;
    Callbacks cb = {logger, calloc, free, NULL, NULL};
    double h = atof(argv[5]);
    int nsteps = atoi(argv[6]);
    Pair p;
    memset(&p, 0, sizeof p);
    p.track = &track;
    p.vehicle = &vehicle;
    load(&track, argv[1]);
    load(&vehicle, argv[3]);
    p.n = parse_vrs(argv[8], p.tvr, 3 * MAX_N) / 3;
    if (p.n < 1 || parse_vrs(argv[9], p.vvr, 2 * MAX_N) != 2 * p.n) {
        fprintf(stderr, "pair_host: TRACK_VRS must hold 3 n and VEHICLE_VRS 2 n value references\n");
        return 2;
    }
    track.c = track.instantiate("track", 1, argv[2], "", &cb, 0, 0);
    vehicle.c = vehicle.instantiate("vehicle", 1, argv[4], "", &cb, 0, 0);
    if (!track.c || !vehicle.c) return 1;
    Fmu *both[2] = {&track, &vehicle};
    for (int k = 0; k < 2; k++) {
        check("fmi2SetupExperiment", both[k]->setup(both[k]->c, 0, 0.0, 0.0, 0, 0.0));
        check("fmi2EnterInitializationMode", both[k]->enter(both[k]->c));
    }
    for (int i = 10; i < argc; i++) { /* t:r:VR=VALUE or v:s:VR=VALUE */
        Fmu *f = argv[i][0] == 't' ? &track : &vehicle;
        char kind = argv[i][2], *eq = strchr(argv[i], '=');
        fmi2ValueReference vr = (fmi2ValueReference)strtoul(argv[i] + 4, NULL, 10);
        if (!eq) return 2;
        if (kind == 'r') {
            double x = strtod(eq + 1, NULL);
            check("fmi2SetReal", f->set_real(f->c, &vr, 1, &x));
        } else if (kind == 'i') {
            int x = atoi(eq + 1);
            check("fmi2SetInteger", f->set_integer(f->c, &vr, 1, &x));
        } else {
            const char *x = eq + 1;
            check("fmi2SetString", f->set_string(f->c, &vr, 1, &x));
        }
    }
    for (int k = 0; k < 2; k++) check("fmi2ExitInitializationMode", both[k]->exit_init(both[k]->c));
    FILE *out = fopen(argv[7], "w");
    if (!out) return 2;
    double y[2 * MAX_N], ref[10 * MAX_N], again[10 * MAX_N], P_saved[MAX_N];
    size_t nP = sizeof(double) * (size_t)p.n;
    int half = nsteps / 2;
    for (int k = 0; k <= nsteps; k++) {
        solve(&p, y);
        fprintf(out, "%d %.17g", k, k * h);
        for (int i = 0; i < p.n; i++) fprintf(out, " %.17g %.17g %.17g", p.P[i], y[i], y[p.n + i]);
        fprintf(out, "\n");
        if (k == half && k + 10 <= nsteps) { /* the state round trip */
            fmi2FMUstate ts = save(&track), vs = save(&vehicle);
            memcpy(P_saved, p.P, nP);
            for (int pass = 0; pass < 2; pass++) {
                double *rec = pass ? again : ref;
                if (pass) {
                    check("fmi2SetFMUstate", track.set_state(track.c, ts));
                    check("fmi2SetFMUstate", vehicle.set_state(vehicle.c, vs));
                    memcpy(p.P, P_saved, nP); /* the state holds the inputs as they were solved */
                }
                for (int j = 0; j < 10; j++) {
                    step(&p, (k + j) * h, h);
                    solve(&p, y);
                    memcpy(rec + j * p.n, p.P, nP);
                }
            }
            printf(memcmp(ref, again, 10 * nP) == 0 ? "state round trip ok\n" : "state round trip DIFFERS\n");
            check("fmi2SetFMUstate", track.set_state(track.c, ts));
            check("fmi2SetFMUstate", vehicle.set_state(vehicle.c, vs));
            check("fmi2FreeFMUstate", track.free_state(track.c, &ts));
            check("fmi2FreeFMUstate", vehicle.free_state(vehicle.c, &vs));
            memcpy(p.P, P_saved, nP);
        }
        if (k < nsteps) step(&p, k * h, h);
    }
    fclose(out);
    for (int k = 0; k < 2; k++) {
        check("fmi2Terminate", both[k]->terminate(both[k]->c));
        check("fmi2Reset", both[k]->reset(both[k]->c));
        both[k]->free_instance(both[k]->c);
        dlclose(both[k]->lib);
    }
    printf("done failures=%d\n", failures);
    return failures ? 1 : 0;
}
