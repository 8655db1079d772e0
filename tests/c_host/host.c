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
 * Exit code 0 when every call returned fmi2OK or fmi2Warning, 1 otherwise; with the
 * environment variable HOST_EXIT=_exit the host leaves through _exit(), skipping exit handlers.
 *
 * The FMI 2.0 types are declared here (the standard's fmi2FunctionTypes.h, reduced to what
 * the host calls), so that the host needs no header from elsewhere.
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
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

#define MAX_OUTPUTS 64

static int failures = 0;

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

static void check(const char *what, fmi2Status status) {
    if (status > fmi2Warning) {
        fprintf(stderr, "host: %s returned status %d\n", what, (int)status);
        failures++;
    }
}

int main(int argc, char **argv) {
    if (argc < 11) {
        fprintf(stderr, "usage: host BINARY MODEL_IDENTIFIER GUID RESOURCE_URI STEP NSTEPS "
                        "INPUT_VR INPUT_FILE OUT_FILE OUTPUT_VRS [r:VR=VALUE | s:VR=VALUE]...\n");
        return 2;
    }
    const char *binary = argv[1], *guid = argv[3], *resources = argv[4];
    double h = atof(argv[5]);
    int nsteps = atoi(argv[6]);
    fmi2ValueReference in_vr = (fmi2ValueReference)strtoul(argv[7], NULL, 10);
    const char *input_file = argv[8], *out_file = argv[9];

    fmi2ValueReference out_vr[MAX_OUTPUTS];
    size_t n_out = 0;
    char *vrs = strdup(argv[10]);
    for (char *tok = strtok(vrs, ","); tok && n_out < MAX_OUTPUTS; tok = strtok(NULL, ","))
        out_vr[n_out++] = (fmi2ValueReference)strtoul(tok, NULL, 10);
    free(vrs);

    double *inputs = malloc(sizeof(double) * (size_t)(nsteps > 0 ? nsteps : 1));
    FILE *in = fopen(input_file, "r");
    if (!in) {
        perror(input_file);
        return 2;
    }
    for (int k = 0; k < nsteps; k++) {
        if (fscanf(in, "%lf", &inputs[k]) != 1) {
            fprintf(stderr, "host: %s has fewer than %d numbers\n", input_file, nsteps);
            return 2;
        }
    }
    fclose(in);

    void *lib = dlopen(binary, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "host: dlopen failed: %s\n", dlerror());
        return 2;
    }
    Instantiate_t instantiate = (Instantiate_t)symbol(lib, "fmi2Instantiate");
    SetupExperiment_t setup = (SetupExperiment_t)symbol(lib, "fmi2SetupExperiment");
    Component_t enter_init = (Component_t)symbol(lib, "fmi2EnterInitializationMode");
    Component_t exit_init = (Component_t)symbol(lib, "fmi2ExitInitializationMode");
    Component_t terminate = (Component_t)symbol(lib, "fmi2Terminate");
    FreeInstance_t free_instance = (FreeInstance_t)symbol(lib, "fmi2FreeInstance");
    SetReal_t set_real = (SetReal_t)symbol(lib, "fmi2SetReal");
    GetReal_t get_real = (GetReal_t)symbol(lib, "fmi2GetReal");
    SetInteger_t set_integer = (SetInteger_t)symbol(lib, "fmi2SetInteger");
    SetString_t set_string = (SetString_t)symbol(lib, "fmi2SetString");
    DoStep_t do_step = (DoStep_t)symbol(lib, "fmi2DoStep");

    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c = instantiate("c_host", fmi2CoSimulation, guid, resources, &callbacks, 0, 1);
    if (!c) {
        fprintf(stderr, "host: fmi2Instantiate returned NULL\n");
        return 1;
    }
    printf("instantiated\n");
    fflush(stdout);
    check("fmi2SetupExperiment", setup(c, 0, 0.0, 0.0, 0, 0.0));
    check("fmi2EnterInitializationMode", enter_init(c));
    for (int i = 11; i < argc; i++) {
        char kind = argv[i][0];
        char *eq = strchr(argv[i], '=');
        if ((kind != 'r' && kind != 'i' && kind != 's') || argv[i][1] != ':' || !eq) {
            fprintf(stderr, "host: bad parameter argument %s\n", argv[i]);
            return 2;
        }
        fmi2ValueReference vr = (fmi2ValueReference)strtoul(argv[i] + 2, NULL, 10);
        if (kind == 'r') {
            fmi2Real value = strtod(eq + 1, NULL);
            check("fmi2SetReal", set_real(c, &vr, 1, &value));
        } else if (kind == 'i') {
            fmi2Integer value = (fmi2Integer)strtol(eq + 1, NULL, 10);
            check("fmi2SetInteger", set_integer(c, &vr, 1, &value));
        } else {
            fmi2String value = eq + 1;
            check("fmi2SetString", set_string(c, &vr, 1, &value));
        }
    }
    check("fmi2ExitInitializationMode", exit_init(c));

    FILE *out = fopen(out_file, "w");
    if (!out) {
        perror(out_file);
        return 2;
    }
    fmi2Real y[MAX_OUTPUTS];
    check("fmi2GetReal", get_real(c, out_vr, n_out, y));
    fprintf(out, "0 %.17g", 0.0);
    for (size_t j = 0; j < n_out; j++) fprintf(out, " %.17g", y[j]);
    fprintf(out, "\n");
    for (int k = 0; k < nsteps; k++) {
        double t = k * h; /* t0 + k h, never a running sum */
        check("fmi2SetReal", set_real(c, &in_vr, 1, &inputs[k]));
        check("fmi2DoStep", do_step(c, t, h, 1));
        check("fmi2GetReal", get_real(c, out_vr, n_out, y));
        fprintf(out, "%d %.17g", k + 1, (k + 1) * h);
        for (size_t j = 0; j < n_out; j++) fprintf(out, " %.17g", y[j]);
        fprintf(out, "\n");
    }
    fclose(out);
    printf("stepped %d\n", nsteps);
    fflush(stdout);

    check("fmi2Terminate", terminate(c));
    printf("terminated\n");
    fflush(stdout);
    free_instance(c);
    printf("freed failures=%d\n", failures);
    fflush(stdout);
    free(inputs);
    /* HOST_EXIT=_exit skips the exit handlers: pythonfmu 0.7's exit-time finaliser reads
       freed memory and may crash the process after the run (docs/interop.md) */
    const char *how = getenv("HOST_EXIT");
    if (how && strcmp(how, "_exit") == 0) _exit(failures ? 1 : 0);
    return failures ? 1 : 0;
}
