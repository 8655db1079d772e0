/*
 * wheelrail's standalone FMI 2.0 layer, part 2: FMU states (get, set, free, serialise), the
 * status functions and the functions these FMUs do not support.  An FMU state is a copy of the
 * instance's dynamic block (no pointers inside); its serialisation is that block behind a
 * header (magic, version, size), refused unless all three match.  The instance keeps a list
 * of the states it made: one it did not make, or freed, is refused (fmi2Error) without being
 * read, and fmi2FreeInstance frees those the host left.
 */
#include <stdlib.h>
#include <string.h>

#include "wr_instance.h"

/* Serialised state: magic, format version, the block's size. */
#define STATE_MAGIC 0x57525354u /* "WRST" */
#define STATE_VERSION 1u

typedef struct {
    unsigned magic, version;
    size_t size;
} StateHeader;

FMI2_Export fmi2Status fmi2CancelStep(fmi2Component c) {
    Instance *in = c;
    if (in) wr_say(in, fmi2Error, "fmi2CancelStep: steps are never asynchronous here");
    return fmi2Error;
}

/* The status functions: after a step or fmi2Terminate only; what is known is the last
 * step's status (fmi2OK: steps are synchronous), the last successful time, and that the
 * FMU does not ask to terminate; anything else is fmi2Discard. */
static fmi2Status status_call(fmi2Component c, const char *call, int known) {
    Instance *in = c;
    if (!in) return fmi2Error;
    if (in->head->phase != PH_RUN && in->head->phase != PH_TERMINATED) {
        wr_say(in, fmi2Error, "%s: only after a step or fmi2Terminate", call);
        return fmi2Error;
    }
    if (!known) wr_say(in, fmi2Discard, "%s: no such status here", call);
    return known ? fmi2OK : fmi2Discard;
}

FMI2_Export fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) {
    fmi2Status r = status_call(c, "fmi2GetStatus", s == fmi2DoStepStatus);
    if (r == fmi2OK) *v = fmi2OK;
    return r;
}

FMI2_Export fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) {
    fmi2Status r = status_call(c, "fmi2GetRealStatus", s == fmi2LastSuccessfulTime);
    if (r == fmi2OK) *v = ((Instance *)c)->head->time;
    return r;
}

FMI2_Export fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) {
    (void)s;
    (void)v;
    return status_call(c, "fmi2GetIntegerStatus", 0);
}

FMI2_Export fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) {
    fmi2Status r = status_call(c, "fmi2GetBooleanStatus", s == fmi2Terminated);
    if (r == fmi2OK) *v = fmi2False;
    return r;
}

FMI2_Export fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) {
    (void)s;
    (void)v;
    return status_call(c, "fmi2GetStringStatus", 0);
}

FMI2_Export fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                                   const fmi2Integer order[], const fmi2Real value[]) {
    Instance *in = c;
    (void)vr; (void)n; (void)order; (void)value;
    if (in) wr_say(in, fmi2Error, "fmi2SetRealInputDerivatives: not supported (canInterpolateInputs = false)");
    return fmi2Error;
}

FMI2_Export fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                                    const fmi2Integer order[], fmi2Real value[]) {
    Instance *in = c;
    (void)vr; (void)n; (void)order; (void)value;
    if (in) wr_say(in, fmi2Error, "fmi2GetRealOutputDerivatives: not supported (maxOutputDerivativeOrder = 0)");
    return fmi2Error;
}

FMI2_Export fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                                    const fmi2ValueReference z[], size_t nz,
                                                    const fmi2Real du[], fmi2Real dz[]) {
    Instance *in = c;
    (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz;
    if (in) wr_say(in, fmi2Error, "fmi2GetDirectionalDerivative: not supported (providesDirectionalDerivative = false)");
    return fmi2Error;
}

/* -- FMU state -------------------------------------------------------------------------- */
static int find_state(const Instance *in, const void *state) {
    for (size_t i = 0; i < in->n_states; i++)
        if (in->states[i] == state) return (int)i;
    return -1;
}

/* Whether `state` is one of this instance's live states (else logged). */
static int known_state(Instance *in, const char *call, const void *state) {
    if (state && find_state(in, state) >= 0) return 1;
    wr_say(in, fmi2Error, "%s: %s", call, state ? "not a live FMU state of this instance (freed, or another's)"
                                                : "no state given");
    return 0;
}

/* A new state of the instance's block size, registered; NULL if out of memory. */
static void *new_state(Instance *in) {
    if (in->n_states == in->cap_states) {
        size_t cap = in->cap_states ? 2 * in->cap_states : 4;
        void **grown = realloc(in->states, cap * sizeof *grown);
        if (!grown) return NULL;
        in->states = grown, in->cap_states = cap;
    }
    void *copy = malloc(in->dyn_size);
    if (copy) in->states[in->n_states++] = copy;
    return copy;
}

void wr_free_states(Instance *in) {
    for (size_t i = 0; i < in->n_states; i++) free(in->states[i]);
    free(in->states);
    in->states = NULL, in->n_states = in->cap_states = 0;
}

FMI2_Export fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    Instance *in = c;
    unsigned char *copy;
    if (!in || !state) return fmi2Error;
    if (*state && !known_state(in, "fmi2GetFMUstate", *state)) return fmi2Error;
    copy = *state ? *state : new_state(in);  /* a state given back is overwritten */
    if (!copy) {
        wr_say(in, fmi2Error, "fmi2GetFMUstate: out of memory");
        return wr_failed(in);
    }
    memcpy(copy, in->dyn, in->dyn_size);
    *state = copy;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    Instance *in = c;
    if (!in) return fmi2Error;
    if (!known_state(in, "fmi2SetFMUstate", state)) return fmi2Error;
    memcpy(in->dyn, state, in->dyn_size);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    Instance *in = c;
    int i;
    if (!in) return fmi2Error;
    if (!state || !*state) return fmi2OK; /* nothing to free */
    if (!known_state(in, "fmi2FreeFMUstate", *state)) return fmi2Error;
    i = find_state(in, *state);
    free(*state);
    in->states[i] = in->states[--in->n_states];
    *state = NULL;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    Instance *in = c;
    if (!in || !size) return fmi2Error;
    if (!known_state(in, "fmi2SerializedFMUstateSize", state)) return fmi2Error;
    *size = sizeof(StateHeader) + in->dyn_size;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    Instance *in = c;
    StateHeader head;
    if (!in || !bytes) return fmi2Error;
    if (!known_state(in, "fmi2SerializeFMUstate", state)) return fmi2Error;
    if (size < sizeof head + in->dyn_size) {
        wr_say(in, fmi2Error, "fmi2SerializeFMUstate: the buffer holds %g bytes, the state needs %g",
            (double)size, (double)(sizeof head + in->dyn_size));
        return wr_failed(in);
    }
    head.magic = STATE_MAGIC;
    head.version = STATE_VERSION;
    head.size = in->dyn_size;
    memcpy(bytes, &head, sizeof head);
    memcpy(bytes + sizeof head, state, in->dyn_size);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size,
                                               fmi2FMUstate *state) {
    Instance *in = c;
    StateHeader head;
    unsigned char *copy;
    if (!in || !state || !bytes) return fmi2Error;
    if (size != sizeof head + in->dyn_size) {
        wr_say(in, fmi2Error, "fmi2DeSerializeFMUstate: %g bytes are not a state of this FMU", (double)size);
        return wr_failed(in);
    }
    memcpy(&head, bytes, sizeof head);
    if (head.magic != STATE_MAGIC || head.version != STATE_VERSION || head.size != in->dyn_size) {
        wr_say(in, fmi2Error, "fmi2DeSerializeFMUstate: the bytes are not a state of this FMU");
        return wr_failed(in);
    }
    copy = new_state(in);
    if (!copy) {
        wr_say(in, fmi2Error, "fmi2DeSerializeFMUstate: out of memory");
        return fmi2Error;
    }
    memcpy(copy, bytes + sizeof head, in->dyn_size);
    *state = copy;
    return fmi2OK;
}
