/*
 * A minimal FMI 3.0 co-simulation host in C, used by tests/test_standalone_fmi3_host.py.
 *
 * It dlopens an FMU's binary (binaries/x86_64-linux/ID.so of the extracted FMU), runs one
 * instance for a number of steps with an array input and writes the outputs after
 * initialisation and after every step to a file:
 *
 *   host3 BINARY TOKEN STEP NSTEPS INPUT_VR N_IN INPUT_FILE OUT_FILE OUTPUTS [s:VR=VALUE | r:VR=VALUE]...
 *
 *   INPUT_FILE  NSTEPS lines of N_IN numbers: the input array set before fmi3DoStep(t_k, STEP)
 *   OUTPUTS     comma-separated VR:COUNT of the Float64 outputs to record (COUNT elements each)
 *   s:/r:       String / Float64 (scalar) parameters set in initialisation mode
 *
 * OUT_FILE gets one line per communication point, "k t y1 y2 ..." (%.17g).  Every fmi3DoStep
 * must return fmi3OK with lastSuccessfulTime = t + STEP and no event, termination or early
 * return.  With HOST_STATES=1 the life cycle also exercises: fmi3GetFMUState and
 * fmi3SerializeFMUState after half the steps; at the end fmi3SetFMUState and the second half
 * again (bit for bit), the same from fmi3DeserializeFMUState; a freed state given to
 * fmi3SetFMUState (fmi3Error, not read: the sanitizer test); fmi3Reset and the first steps again
 * (bit for bit); n_contacts (VR 1) set to another value in configuration mode (fmi3Error).
 * HOST_RESOURCES, if set, is the resourcePath given to fmi3InstantiateCoSimulation (the FMU's
 * extracted resources/ folder, with its trailing separator; "" otherwise).
 * Exit code 0 when every call returned what it should ("freed failures=0" on stdout).
 * The FMI 3.0 types are declared here, so that the host needs no header from elsewhere.
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *fmi3Instance;
typedef void *fmi3FMUState;
typedef uint32_t fmi3ValueReference;
typedef enum { fmi3OK, fmi3Warning, fmi3Discard, fmi3Error, fmi3Fatal } fmi3Status;
typedef void (*LogMessage_t)(void *, fmi3Status, const char *, const char *);

typedef fmi3Instance (*Instantiate_t)(const char *, const char *, const char *, bool, bool, bool, bool,
                                      const fmi3ValueReference[], size_t, void *, LogMessage_t, void (*)(void));
typedef fmi3Status (*EnterInit_t)(fmi3Instance, bool, double, double, bool, double);
typedef fmi3Status (*Instance_t)(fmi3Instance);
typedef void (*FreeInstance_t)(fmi3Instance);
typedef fmi3Status (*SetFloat64_t)(fmi3Instance, const fmi3ValueReference[], size_t, const double[], size_t);
typedef fmi3Status (*GetFloat64_t)(fmi3Instance, const fmi3ValueReference[], size_t, double[], size_t);
typedef fmi3Status (*SetString_t)(fmi3Instance, const fmi3ValueReference[], size_t, const char *const[], size_t);
typedef fmi3Status (*SetUInt64_t)(fmi3Instance, const fmi3ValueReference[], size_t, const uint64_t[], size_t);
typedef fmi3Status (*DoStep_t)(fmi3Instance, double, double, bool, bool *, bool *, bool *, double *);
typedef fmi3Status (*GetState_t)(fmi3Instance, fmi3FMUState *);
typedef fmi3Status (*SetState_t)(fmi3Instance, fmi3FMUState);
typedef fmi3Status (*FreeState_t)(fmi3Instance, fmi3FMUState *);
typedef fmi3Status (*StateSize_t)(fmi3Instance, fmi3FMUState, size_t *);
typedef fmi3Status (*Serialize_t)(fmi3Instance, fmi3FMUState, uint8_t[], size_t);
typedef fmi3Status (*Deserialize_t)(fmi3Instance, const uint8_t[], size_t, fmi3FMUState *);

#define MAX_OUTPUTS 64
#define N_CONTACTS_VR 1

typedef struct {
    Instantiate_t instantiate;
    EnterInit_t enter_init;
    Instance_t exit_init, terminate, reset, enter_config, exit_config;
    FreeInstance_t free_instance;
    SetFloat64_t set_float64;
    GetFloat64_t get_float64;
    SetString_t set_string;
    SetUInt64_t set_uint64;
    DoStep_t do_step;
    GetState_t get_state;
    SetState_t set_state;
    FreeState_t free_state;
    StateSize_t state_size;
    Serialize_t serialize;
    Deserialize_t deserialize;
} Api;

typedef struct {
    Api api;
    const char *token, *out_file;
    double h;
    int nsteps, n_in;
    fmi3ValueReference in_vr;
    double *inputs;                 /* nsteps x n_in */
    fmi3ValueReference out_vr[MAX_OUTPUTS];
    size_t n_out_vr, n_out;         /* references, elements */
    char **params;
    int n_params, states, failures;
} Plan;

static void logger(void *env, fmi3Status status, const char *category, const char *message) {
    (void)env;
    fprintf(stderr, "[fmu] status=%d category=%s: %s\n", (int)status, category ? category : "",
            message ? message : "");
}

static void *symbol(void *lib, const char *name) {
    void *p = dlsym(lib, name);
    if (!p) {
        fprintf(stderr, "host3: missing symbol %s: %s\n", name, dlerror());
        exit(2);
    }
    return p;
}

static void expect(Plan *p, const char *what, fmi3Status status, fmi3Status expected) {
    if (status != expected) {
        fprintf(stderr, "host3: %s returned status %d, expected %d\n", what, (int)status, (int)expected);
        p->failures++;
    }
}

static void set_parameters(Plan *p, fmi3Instance c) {
    for (int i = 0; i < p->n_params; i++) {
        const char *arg = p->params[i], *eq = strchr(arg, '=');
        if ((arg[0] != 's' && arg[0] != 'r') || arg[1] != ':' || !eq) {
            fprintf(stderr, "host3: bad parameter argument %s\n", arg);
            p->failures++;
            continue;
        }
        fmi3ValueReference vr = (fmi3ValueReference)strtoul(arg + 2, NULL, 10);
        if (arg[0] == 's') {
            const char *value = eq + 1;
            expect(p, "fmi3SetString", p->api.set_string(c, &vr, 1, &value, 1), fmi3OK);
        } else {
            double value = strtod(eq + 1, NULL);
            expect(p, "fmi3SetFloat64", p->api.set_float64(c, &vr, 1, &value, 1), fmi3OK);
        }
    }
}

/* Steps k0 .. k1-1; the outputs after each into rows[k] (and, if `out`, the file). */
static void steps(Plan *p, fmi3Instance c, int k0, int k1, double *rows, FILE *out) {
    for (int k = k0; k < k1; k++) {
        double t = k * p->h, last = -1.0; /* t0 + k h, never a running sum */
        bool event = true, terminate = true, early = true;
        double *y = rows + (size_t)k * p->n_out;
        expect(p, "fmi3SetFloat64", p->api.set_float64(c, &p->in_vr, 1, p->inputs + (size_t)k * p->n_in,
                                                       (size_t)p->n_in), fmi3OK);
        expect(p, "fmi3DoStep", p->api.do_step(c, t, p->h, false, &event, &terminate, &early, &last), fmi3OK);
        if (event || terminate || early || last != t + p->h) {
            fprintf(stderr, "host3: fmi3DoStep(%g) out-arguments %d %d %d %.17g\n", t, event, terminate, early, last);
            p->failures++;
        }
        expect(p, "fmi3GetFloat64", p->api.get_float64(c, p->out_vr, p->n_out_vr, y, p->n_out), fmi3OK);
        if (!out) continue;
        fprintf(out, "%d %.17g", k + 1, (k + 1) * p->h);
        for (size_t j = 0; j < p->n_out; j++) fprintf(out, " %.17g", y[j]);
        fprintf(out, "\n");
    }
}

/* Steps k0 .. k1-1 again: they must repeat `rows` bit for bit. */
static void replay(Plan *p, fmi3Instance c, int k0, int k1, const double *rows, const char *what) {
    size_t n = (size_t)p->nsteps * p->n_out, from = (size_t)k0 * p->n_out, to = (size_t)k1 * p->n_out;
    double *again = calloc(n ? n : 1, sizeof *again);
    steps(p, c, k0, k1, again, NULL);
    if (memcmp(again + from, rows + from, (to - from) * sizeof *again) != 0) {
        fprintf(stderr, "host3: the steps after %s differ from the first run\n", what);
        p->failures++;
    }
    free(again);
}

static void exercise_states(Plan *p, fmi3Instance c, fmi3FMUState state, int half, const double *rows) {
    size_t size = 0;
    fmi3FMUState restored = NULL, stale;
    expect(p, "fmi3SerializedFMUStateSize", p->api.state_size(c, state, &size), fmi3OK);
    uint8_t *bytes = malloc(size ? size : 1);
    expect(p, "fmi3SerializeFMUState", p->api.serialize(c, state, bytes, size), fmi3OK);
    expect(p, "fmi3SetFMUState", p->api.set_state(c, state), fmi3OK);
    replay(p, c, half, p->nsteps, rows, "fmi3SetFMUState");
    expect(p, "fmi3DeserializeFMUState", p->api.deserialize(c, bytes, size, &restored), fmi3OK);
    expect(p, "fmi3SetFMUState", p->api.set_state(c, restored), fmi3OK);
    replay(p, c, half, p->nsteps, rows, "fmi3DeserializeFMUState");
    free(bytes);
    stale = restored;
    expect(p, "fmi3FreeFMUState", p->api.free_state(c, &restored), fmi3OK);
    expect(p, "fmi3SetFMUState(freed state)", p->api.set_state(c, stale), fmi3Error);
    expect(p, "fmi3FreeFMUState", p->api.free_state(c, &state), fmi3OK);
    /* fmi3Reset: back to the start, the first steps again */
    expect(p, "fmi3Reset", p->api.reset(c), fmi3OK);
    uint64_t other = 1000;
    fmi3ValueReference vr = N_CONTACTS_VR;
    expect(p, "fmi3EnterConfigurationMode", p->api.enter_config(c), fmi3OK);
    expect(p, "fmi3SetUInt64(n_contacts = 1000)", p->api.set_uint64(c, &vr, 1, &other, 1), fmi3Error);
    expect(p, "fmi3Reset", p->api.reset(c), fmi3OK);
    expect(p, "fmi3EnterInitializationMode", p->api.enter_init(c, false, 0.0, 0.0, false, 0.0), fmi3OK);
    set_parameters(p, c);
    expect(p, "fmi3ExitInitializationMode", p->api.exit_init(c), fmi3OK);
    replay(p, c, 0, half, rows, "fmi3Reset");
}

static int lifecycle(Plan *p) {
    const char *resources = getenv("HOST_RESOURCES");
    fmi3Instance c = p->api.instantiate("c_host3", p->token, resources ? resources : "", false, true, false, false,
                                        NULL, 0, NULL, logger, NULL);
    if (!c) {
        fprintf(stderr, "host3: fmi3InstantiateCoSimulation returned NULL\n");
        return -1;
    }
    expect(p, "fmi3EnterInitializationMode", p->api.enter_init(c, false, 0.0, 0.0, false, 0.0), fmi3OK);
    set_parameters(p, c);
    expect(p, "fmi3ExitInitializationMode", p->api.exit_init(c), fmi3OK);
    double *rows = calloc((size_t)(p->nsteps > 0 ? p->nsteps : 1) * p->n_out, sizeof *rows), y[MAX_OUTPUTS * 32];
    FILE *out = fopen(p->out_file, "w");
    if (!out || !rows) return -1;
    expect(p, "fmi3GetFloat64", p->api.get_float64(c, p->out_vr, p->n_out_vr, y, p->n_out), fmi3OK);
    fprintf(out, "0 %.17g", 0.0);
    for (size_t j = 0; j < p->n_out; j++) fprintf(out, " %.17g", y[j]);
    fprintf(out, "\n");
    int half = p->states ? p->nsteps / 2 : p->nsteps;
    fmi3FMUState state = NULL;
    steps(p, c, 0, half, rows, out);
    if (p->states) {
        expect(p, "fmi3GetFMUState", p->api.get_state(c, &state), fmi3OK);
        steps(p, c, half, p->nsteps, rows, out);
    }
    fclose(out);
    printf("stepped %d\n", p->nsteps);
    if (p->states) exercise_states(p, c, state, half, rows);
    free(rows);
    expect(p, "fmi3Terminate", p->api.terminate(c), fmi3OK);
    p->api.free_instance(c);
    return 0;
}

static void load_api(void *lib, Api *a) {
    a->instantiate = (Instantiate_t)symbol(lib, "fmi3InstantiateCoSimulation");
    a->enter_init = (EnterInit_t)symbol(lib, "fmi3EnterInitializationMode");
    a->exit_init = (Instance_t)symbol(lib, "fmi3ExitInitializationMode");
    a->terminate = (Instance_t)symbol(lib, "fmi3Terminate");
    a->reset = (Instance_t)symbol(lib, "fmi3Reset");
    a->enter_config = (Instance_t)symbol(lib, "fmi3EnterConfigurationMode");
    a->exit_config = (Instance_t)symbol(lib, "fmi3ExitConfigurationMode");
    a->free_instance = (FreeInstance_t)symbol(lib, "fmi3FreeInstance");
    a->set_float64 = (SetFloat64_t)symbol(lib, "fmi3SetFloat64");
    a->get_float64 = (GetFloat64_t)symbol(lib, "fmi3GetFloat64");
    a->set_string = (SetString_t)symbol(lib, "fmi3SetString");
    a->set_uint64 = (SetUInt64_t)symbol(lib, "fmi3SetUInt64");
    a->do_step = (DoStep_t)symbol(lib, "fmi3DoStep");
    a->get_state = (GetState_t)symbol(lib, "fmi3GetFMUState");
    a->set_state = (SetState_t)symbol(lib, "fmi3SetFMUState");
    a->free_state = (FreeState_t)symbol(lib, "fmi3FreeFMUState");
    a->state_size = (StateSize_t)symbol(lib, "fmi3SerializedFMUStateSize");
    a->serialize = (Serialize_t)symbol(lib, "fmi3SerializeFMUState");
    a->deserialize = (Deserialize_t)symbol(lib, "fmi3DeserializeFMUState");
}

int main(int argc, char **argv) {
    Plan p;
    if (argc < 10) {
        fprintf(stderr, "usage: host3 BINARY TOKEN STEP NSTEPS INPUT_VR N_IN INPUT_FILE OUT_FILE OUTPUTS "
                        "[s:VR=VALUE | r:VR=VALUE]...\n");
        return 2;
    }
    memset(&p, 0, sizeof p);
    p.token = argv[2];
    p.h = atof(argv[3]);
    p.nsteps = atoi(argv[4]);
    p.in_vr = (fmi3ValueReference)strtoul(argv[5], NULL, 10);
    p.n_in = atoi(argv[6]);
    p.out_file = argv[8];
    p.params = argv + 10;
    p.n_params = argc - 10;
    const char *states = getenv("HOST_STATES");
    p.states = states && strcmp(states, "1") == 0;
    char *spec = strdup(argv[9]);
    for (char *tok = strtok(spec, ","); tok && p.n_out_vr < MAX_OUTPUTS; tok = strtok(NULL, ",")) {
        char *colon = strchr(tok, ':');
        p.out_vr[p.n_out_vr++] = (fmi3ValueReference)strtoul(tok, NULL, 10);
        p.n_out += colon ? strtoul(colon + 1, NULL, 10) : 1;
    }
    free(spec);
    if (p.n_out > MAX_OUTPUTS * 32) return 2;
    p.inputs = malloc(sizeof(double) * (size_t)(p.nsteps > 0 ? p.nsteps : 1) * (size_t)(p.n_in > 0 ? p.n_in : 1));
    FILE *in = fopen(argv[7], "r");
    if (!in || !p.inputs) return 2;
    for (int k = 0; k < p.nsteps * p.n_in; k++)
        if (fscanf(in, "%lf", &p.inputs[k]) != 1) {
            fprintf(stderr, "host3: %s has fewer than %d numbers\n", argv[7], p.nsteps * p.n_in);
            return 2;
        }
    fclose(in);
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "host3: dlopen failed: %s\n", dlerror());
        return 2;
    }
    load_api(lib, &p.api);
    if (lifecycle(&p) < 0) return 1;
    free(p.inputs);
    dlclose(lib);
    printf("freed failures=%d\n", p.failures);
    return p.failures ? 1 : 0;
}
