/*
 * A minimal FMI 2.0 co-simulation host in C, used by tests/test_c_host.py.
 *
 * It dlopens an FMU's binary from the extracted FMU, runs one instance for a number of
 * steps and writes the outputs after initialisation and after every step to a file:
 *
 *   host BINARY MODEL_IDENTIFIER GUID RESOURCE_URI STEP NSTEPS INPUT_VR INPUT_FILE OUT_FILE
 *        OUTPUT_VRS [r:VR=VALUE | i:VR=VALUE | s:VR=VALUE]...
 *
 *   INPUT_FILE  NSTEPS numbers, one a line: the input set before doStep(t_k, STEP)
 *   OUTPUT_VRS  comma-separated value references of the Real outputs to record
 *   r:/i:/s:    Real / Integer / String parameters set in initialisation mode
 *
 * OUT_FILE gets one line per communication point, "k t y1 y2 ..." (%.17g), and is closed
 * before fmi2Terminate, so the results survive a crash at process exit.  On stdout the
 * host reports each phase ("terminated", "freed") and every FMU log message on stderr.
 * Exit code 0 when every call returned the expected status (fmi2OK or fmi2Warning, unless
 * said otherwise below), 1 otherwise.  Environment:
 *
 *   HOST_EXIT=_exit   leave through _exit(), skipping the exit handlers;
 *   HOST_THREADS=N    run N instances at once, one life cycle each in its own thread (pthread),
 *                     writing OUT_FILE.1 ... OUT_FILE.N (1 <= N <= MAX_THREADS);
 *   HOST_STATES=1     the life cycle also exercises the FMU-state functions and debug logging:
 *                     after half the steps fmi2GetFMUstate, fmi2Serialize...; at the end
 *                     fmi2SetFMUstate and the second half again (outputs must repeat bit for
 *                     bit), the same from fmi2DeSerializeFMUstate, then a freed state passed to
 *                     fmi2SetFMUstate and fmi2FreeFMUstate (must be fmi2Error, without reading
 *                     it: the sanitizer test), a state overwritten in place and left for
 *                     fmi2FreeInstance to free, and fmi2SetDebugLogging with NULL categories
 *                     (0 of them: fmi2OK; a NULL entry: fmi2Warning; a NULL array for 2: fmi2Error).
 *
 * The FMI 2.0 types are declared here (the standard's fmi2FunctionTypes.h, reduced to what
 * the host calls), so that the host needs no header from elsewhere.
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef const char *fmi2String;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef void *fmi2FMUstate;
typedef char fmi2Byte;

typedef struct {
    void (*logger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

typedef fmi2Component (*Instantiate_t)(fmi2String, fmi2Type, fmi2String, fmi2String,
                                       const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
typedef fmi2Status (*SetupExperiment_t)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, fmi2Real);
typedef fmi2Status (*Component_t)(fmi2Component);
typedef void (*FreeInstance_t)(fmi2Component);
typedef fmi2Status (*SetReal_t)(fmi2Component, const fmi2ValueReference[], size_t, const fmi2Real[]);
typedef fmi2Status (*GetReal_t)(fmi2Component, const fmi2ValueReference[], size_t, fmi2Real[]);
typedef fmi2Status (*SetInteger_t)(fmi2Component, const fmi2ValueReference[], size_t, const fmi2Integer[]);
typedef fmi2Status (*SetString_t)(fmi2Component, const fmi2ValueReference[], size_t, const fmi2String[]);
typedef fmi2Status (*DoStep_t)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
typedef fmi2Status (*SetDebugLogging_t)(fmi2Component, fmi2Boolean, size_t, const fmi2String[]);
typedef fmi2Status (*GetFMUstate_t)(fmi2Component, fmi2FMUstate *);
typedef fmi2Status (*SetFMUstate_t)(fmi2Component, fmi2FMUstate);
typedef fmi2Status (*FreeFMUstate_t)(fmi2Component, fmi2FMUstate *);
typedef fmi2Status (*SerializedFMUstateSize_t)(fmi2Component, fmi2FMUstate, size_t *);
typedef fmi2Status (*SerializeFMUstate_t)(fmi2Component, fmi2FMUstate, fmi2Byte[], size_t);
typedef fmi2Status (*DeSerializeFMUstate_t)(fmi2Component, const fmi2Byte[], size_t, fmi2FMUstate *);

#define MAX_OUTPUTS 64
#define MAX_THREADS 16

/* The FMU's functions, looked up once. */
typedef struct {
    Instantiate_t instantiate;
    SetupExperiment_t setup;
    Component_t enter_init, exit_init, terminate;
    FreeInstance_t free_instance;
    SetReal_t set_real;
    GetReal_t get_real;
    SetInteger_t set_integer;
    SetString_t set_string;
    DoStep_t do_step;
    SetDebugLogging_t set_debug_logging;
    GetFMUstate_t get_state;
    SetFMUstate_t set_state;
    FreeFMUstate_t free_state;
    SerializedFMUstateSize_t state_size;
    SerializeFMUstate_t serialize;
    DeSerializeFMUstate_t deserialize;
} Api;

/* What one life cycle does (shared, read-only) and what it found (its own). */
typedef struct {
    const Api *api;
    const char *guid, *resources;
    double h;
    int nsteps;
    fmi2ValueReference in_vr;
    const double *inputs;
    fmi2ValueReference out_vr[MAX_OUTPUTS];
    size_t n_out;
    char **params; /* the r:/i:/s: arguments */
    int n_params;
    int states; /* HOST_STATES=1 */
} Plan;

typedef struct {
    const Plan *plan;
    char name[32];
    char out_file[4096];
    int failures;
} Run;

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env;
    /* the message is printed as it is: the FMU passes no format arguments */
    fprintf(stderr, "[%s] status=%d category=%s: %s\n", instance ? instance : "?", (int)status,
            category ? category : "", message ? message : "");
}

static void *symbol(void *lib, const char *name) {
    void *p = dlsym(lib, name);
    if (!p) {
        fprintf(stderr, "host: missing symbol %s: %s\n", name, dlerror());
        exit(2);
    }
    return p;
}

/* A call that must give fmi2OK or fmi2Warning. */
static void check(Run *run, const char *what, fmi2Status status) {
    if (status > fmi2Warning) {
        fprintf(stderr, "host %s: %s returned status %d\n", run->name, what, (int)status);
        run->failures++;
    }
}

/* A call that must give exactly `expected`. */
static void expect(Run *run, const char *what, fmi2Status status, fmi2Status expected) {
    if (status != expected) {
        fprintf(stderr, "host %s: %s returned status %d, expected %d\n", run->name, what, (int)status, (int)expected);
        run->failures++;
    }
}

static int set_parameters(Run *run, fmi2Component c) {
    const Api *api = run->plan->api;
    for (int i = 0; i < run->plan->n_params; i++) {
        const char *arg = run->plan->params[i];
        char kind = arg[0];
        const char *eq = strchr(arg, '=');
        if ((kind != 'r' && kind != 'i' && kind != 's') || arg[1] != ':' || !eq) {
            fprintf(stderr, "host: bad parameter argument %s\n", arg);
            return -1;
        }
        fmi2ValueReference vr = (fmi2ValueReference)strtoul(arg + 2, NULL, 10);
        if (kind == 'r') {
            fmi2Real value = strtod(eq + 1, NULL);
            check(run, "fmi2SetReal", api->set_real(c, &vr, 1, &value));
        } else if (kind == 'i') {
            fmi2Integer value = (fmi2Integer)strtol(eq + 1, NULL, 10);
            check(run, "fmi2SetInteger", api->set_integer(c, &vr, 1, &value));
        } else {
            fmi2String value = eq + 1;
            check(run, "fmi2SetString", api->set_string(c, &vr, 1, &value));
        }
    }
    return 0;
}

/* Steps k0 .. k1-1; the outputs after each into rows[k] (and, if `out`, the file). */
static void steps(Run *run, fmi2Component c, int k0, int k1, double *rows, FILE *out) {
    const Plan *p = run->plan;
    for (int k = k0; k < k1; k++) {
        double t = k * p->h; /* t0 + k h, never a running sum */
        double *y = rows + (size_t)k * p->n_out;
        check(run, "fmi2SetReal", p->api->set_real(c, &p->in_vr, 1, &p->inputs[k]));
        check(run, "fmi2DoStep", p->api->do_step(c, t, p->h, 1));
        check(run, "fmi2GetReal", p->api->get_real(c, p->out_vr, p->n_out, y));
        if (!out) continue;
        fprintf(out, "%d %.17g", k + 1, (k + 1) * p->h);
        for (size_t j = 0; j < p->n_out; j++) fprintf(out, " %.17g", y[j]);
        fprintf(out, "\n");
    }
}

/* The second half again from `state`: the outputs must repeat bit for bit. */
static void replay(Run *run, fmi2Component c, fmi2FMUstate state, int k0, const double *rows, const char *what) {
    const Plan *p = run->plan;
    size_t n = (size_t)p->nsteps * p->n_out;
    double *again = calloc(n ? n : 1, sizeof *again);
    check(run, "fmi2SetFMUstate", p->api->set_state(c, state));
    steps(run, c, k0, p->nsteps, again, NULL);
    size_t from = (size_t)k0 * p->n_out;
    if (memcmp(again + from, rows + from, (n - from) * sizeof *again) != 0) {
        fprintf(stderr, "host %s: the steps after %s differ from the first run\n", run->name, what);
        run->failures++;
    }
    free(again);
}

/* HOST_STATES: the state functions and debug logging (see the top of the file). */
static void exercise_states(Run *run, fmi2Component c, fmi2FMUstate state, int k0, const double *rows) {
    const Api *api = run->plan->api;
    size_t size = 0;
    check(run, "fmi2SerializedFMUstateSize", api->state_size(c, state, &size));
    fmi2Byte *bytes = malloc(size ? size : 1);
    check(run, "fmi2SerializeFMUstate", api->serialize(c, state, bytes, size));
    replay(run, c, state, k0, rows, "fmi2SetFMUstate");
    fmi2FMUstate restored = NULL;
    check(run, "fmi2DeSerializeFMUstate", api->deserialize(c, bytes, size, &restored));
    replay(run, c, restored, k0, rows, "fmi2DeSerializeFMUstate");
    free(bytes);
    fmi2FMUstate stale = restored;
    check(run, "fmi2FreeFMUstate", api->free_state(c, &restored));
    expect(run, "fmi2SetFMUstate(freed state)", api->set_state(c, stale), fmi2Error);
    expect(run, "fmi2FreeFMUstate(freed state)", api->free_state(c, &stale), fmi2Error);

    /* a state taken, overwritten in place, and left to fmi2FreeInstance (LeakSanitizer would
       report its memory if that did not free it) */
    fmi2FMUstate left = NULL;
    check(run, "fmi2GetFMUstate", api->get_state(c, &left));
    fmi2FMUstate same = left;
    check(run, "fmi2GetFMUstate(overwrite)", api->get_state(c, &left));
    if (left != same) {
        fprintf(stderr, "host %s: fmi2GetFMUstate did not overwrite the state it was given\n", run->name);
        run->failures++;
    }

    fmi2String some[2] = {"logStatusError", NULL};
    expect(run, "fmi2SetDebugLogging(0, NULL)", api->set_debug_logging(c, 1, 0, NULL), fmi2OK);
    expect(run, "fmi2SetDebugLogging(a NULL entry)", api->set_debug_logging(c, 1, 2, some), fmi2Warning);
    expect(run, "fmi2SetDebugLogging(2, NULL)", api->set_debug_logging(c, 1, 2, NULL), fmi2Error);
    expect(run, "fmi2SetDebugLogging(0, NULL)", api->set_debug_logging(c, 1, 0, NULL), fmi2OK);
}

/* One life cycle: instantiate ... free; 0 if it could run (failures counted in run). */
static int lifecycle(Run *run) {
    const Plan *p = run->plan;
    const Api *api = p->api;
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c = api->instantiate(run->name, fmi2CoSimulation, p->guid, p->resources, &callbacks, 0, 1);
    if (!c) {
        fprintf(stderr, "host %s: fmi2Instantiate returned NULL\n", run->name);
        return -1;
    }
    printf("instantiated %s\n", run->name);
    fflush(stdout);
    check(run, "fmi2SetupExperiment", api->setup(c, 0, 0.0, 0.0, 0, 0.0));
    check(run, "fmi2EnterInitializationMode", api->enter_init(c));
    if (set_parameters(run, c) < 0) return -1;
    check(run, "fmi2ExitInitializationMode", api->exit_init(c));

    FILE *out = fopen(run->out_file, "w");
    if (!out) {
        perror(run->out_file);
        return -1;
    }
    fmi2Real y[MAX_OUTPUTS];
    check(run, "fmi2GetReal", api->get_real(c, p->out_vr, p->n_out, y));
    fprintf(out, "0 %.17g", 0.0);
    for (size_t j = 0; j < p->n_out; j++) fprintf(out, " %.17g", y[j]);
    fprintf(out, "\n");
    size_t n = (size_t)(p->nsteps > 0 ? p->nsteps : 1) * p->n_out;
    double *rows = calloc(n ? n : 1, sizeof *rows);
    int half = p->states ? p->nsteps / 2 : p->nsteps;
    steps(run, c, 0, half, rows, out);
    fmi2FMUstate state = NULL;
    if (p->states) {
        check(run, "fmi2GetFMUstate", api->get_state(c, &state));
        steps(run, c, half, p->nsteps, rows, out);
    }
    fclose(out);
    if (p->states) {
        exercise_states(run, c, state, half, rows);
        check(run, "fmi2FreeFMUstate", api->free_state(c, &state));
    }
    free(rows);
    printf("stepped %d\n", p->nsteps);
    fflush(stdout);

    check(run, "fmi2Terminate", api->terminate(c));
    printf("terminated\n");
    fflush(stdout);
    api->free_instance(c);
    return 0;
}

static void *thread_main(void *arg) {
    Run *run = arg;
    if (lifecycle(run) < 0) run->failures++;
    return NULL;
}

static int read_inputs(const char *file, double *inputs, int nsteps) {
    FILE *in = fopen(file, "r");
    if (!in) {
        perror(file);
        return -1;
    }
    for (int k = 0; k < nsteps; k++) {
        if (fscanf(in, "%lf", &inputs[k]) != 1) {
            fprintf(stderr, "host: %s has fewer than %d numbers\n", file, nsteps);
            fclose(in);
            return -1;
        }
    }
    fclose(in);
    return 0;
}

static void load_api(void *lib, Api *api) {
    api->instantiate = (Instantiate_t)symbol(lib, "fmi2Instantiate");
    api->setup = (SetupExperiment_t)symbol(lib, "fmi2SetupExperiment");
    api->enter_init = (Component_t)symbol(lib, "fmi2EnterInitializationMode");
    api->exit_init = (Component_t)symbol(lib, "fmi2ExitInitializationMode");
    api->terminate = (Component_t)symbol(lib, "fmi2Terminate");
    api->free_instance = (FreeInstance_t)symbol(lib, "fmi2FreeInstance");
    api->set_real = (SetReal_t)symbol(lib, "fmi2SetReal");
    api->get_real = (GetReal_t)symbol(lib, "fmi2GetReal");
    api->set_integer = (SetInteger_t)symbol(lib, "fmi2SetInteger");
    api->set_string = (SetString_t)symbol(lib, "fmi2SetString");
    api->do_step = (DoStep_t)symbol(lib, "fmi2DoStep");
    api->set_debug_logging = (SetDebugLogging_t)symbol(lib, "fmi2SetDebugLogging");
    api->get_state = (GetFMUstate_t)symbol(lib, "fmi2GetFMUstate");
    api->set_state = (SetFMUstate_t)symbol(lib, "fmi2SetFMUstate");
    api->free_state = (FreeFMUstate_t)symbol(lib, "fmi2FreeFMUstate");
    api->state_size = (SerializedFMUstateSize_t)symbol(lib, "fmi2SerializedFMUstateSize");
    api->serialize = (SerializeFMUstate_t)symbol(lib, "fmi2SerializeFMUstate");
    api->deserialize = (DeSerializeFMUstate_t)symbol(lib, "fmi2DeSerializeFMUstate");
}

int main(int argc, char **argv) {
    if (argc < 11) {
        fprintf(stderr, "usage: host BINARY MODEL_IDENTIFIER GUID RESOURCE_URI STEP NSTEPS "
                        "INPUT_VR INPUT_FILE OUT_FILE OUTPUT_VRS [r:VR=VALUE | i:VR=VALUE | s:VR=VALUE]...\n");
        return 2;
    }
    Api api;
    Plan plan = {&api, argv[3], argv[4], atof(argv[5]), atoi(argv[6]),
                 (fmi2ValueReference)strtoul(argv[7], NULL, 10), NULL, {0}, 0, argv + 11, argc - 11, 0};
    const char *states = getenv("HOST_STATES"), *threads = getenv("HOST_THREADS");
    plan.states = states && strcmp(states, "1") == 0;
    int n_threads = threads ? atoi(threads) : 0;
    if (n_threads < 0 || n_threads > MAX_THREADS) {
        fprintf(stderr, "host: HOST_THREADS must be 1..%d\n", MAX_THREADS);
        return 2;
    }
    char *vrs = strdup(argv[10]);
    for (char *tok = strtok(vrs, ","); tok && plan.n_out < MAX_OUTPUTS; tok = strtok(NULL, ","))
        plan.out_vr[plan.n_out++] = (fmi2ValueReference)strtoul(tok, NULL, 10);
    free(vrs);
    double *inputs = malloc(sizeof(double) * (size_t)(plan.nsteps > 0 ? plan.nsteps : 1));
    if (!inputs || read_inputs(argv[8], inputs, plan.nsteps) < 0) return 2;
    plan.inputs = inputs;

    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "host: dlopen failed: %s\n", dlerror());
        return 2;
    }
    load_api(lib, &api);

    int failures = 0;
    if (n_threads == 0) { /* one instance, on the main thread */
        Run run = {&plan, "c_host", "", 0};
        snprintf(run.out_file, sizeof run.out_file, "%s", argv[9]);
        if (lifecycle(&run) < 0) return 1;
        failures = run.failures;
    } else {
        Run runs[MAX_THREADS];
        pthread_t ids[MAX_THREADS];
        for (int i = 0; i < n_threads; i++) {
            runs[i] = (Run){&plan, "", "", 0};
            snprintf(runs[i].name, sizeof runs[i].name, "c_host_%d", i + 1);
            snprintf(runs[i].out_file, sizeof runs[i].out_file, "%s.%d", argv[9], i + 1);
            if (pthread_create(&ids[i], NULL, thread_main, &runs[i]) != 0) {
                fprintf(stderr, "host: pthread_create failed\n");
                return 2;
            }
        }
        for (int i = 0; i < n_threads; i++) {
            pthread_join(ids[i], NULL);
            failures += runs[i].failures;
        }
    }
    printf("freed failures=%d\n", failures);
    fflush(stdout);
    free(inputs);
    /* HOST_EXIT=_exit skips the exit handlers: pythonfmu 0.7's exit-time finaliser reads
       freed memory and may crash the process after the run (docs/interop.md) */
    const char *how = getenv("HOST_EXIT");
    if (how && strcmp(how, "_exit") == 0) _exit(failures ? 1 : 0);
    return failures ? 1 : 0;
}
