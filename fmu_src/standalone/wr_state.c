/*
 * wheelrail's standalone FMUs, the FMI-independent core, part 2: FMU states (get, set, free,
 * serialise).  An FMU state is a copy of the instance's dynamic block (no pointers inside);
 * its serialisation is that block behind a header (magic, version, size), refused unless all
 * three match.  The instance keeps a list of the states it made: one it did not make, or
 * freed, is refused (Error) without being read, and FreeInstance frees those the host left.
 * `call` is the FMI function's name (fmi2GetFMUstate, fmi3GetFMUState, ...), for messages.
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

static int find_state(const Instance *in, const void *state) {
    for (size_t i = 0; i < in->n_states; i++)
        if (in->states[i] == state) return (int)i;
    return -1;
}

/* Whether `state` is one of this instance's live states (else logged). */
static int known_state(Instance *in, const char *call, const void *state) {
    if (state && find_state(in, state) >= 0) return 1;
    wr_say(in, WS_ERROR, "%s: %s", call, state ? "not a live FMU state of this instance (freed, or another's)"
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

WrStatus wr_get_state(Instance *in, const char *call, void **state) {
    unsigned char *copy;
    if (!in || !state) return WS_ERROR;
    if (*state && !known_state(in, call, *state)) return WS_ERROR;
    copy = *state ? *state : new_state(in);  /* a state given back is overwritten */
    if (!copy) {
        wr_say(in, WS_ERROR, "%s: out of memory", call);
        return wr_failed(in);
    }
    memcpy(copy, in->dyn, in->dyn_size);
    *state = copy;
    return WS_OK;
}

WrStatus wr_set_state(Instance *in, const char *call, void *state) {
    if (!in) return WS_ERROR;
    if (!known_state(in, call, state)) return WS_ERROR;
    memcpy(in->dyn, state, in->dyn_size);
    return WS_OK;
}

WrStatus wr_free_state(Instance *in, const char *call, void **state) {
    int i;
    if (!in) return WS_ERROR;
    if (!state || !*state) return WS_OK; /* nothing to free */
    if (!known_state(in, call, *state)) return WS_ERROR;
    i = find_state(in, *state);
    free(*state);
    in->states[i] = in->states[--in->n_states];
    *state = NULL;
    return WS_OK;
}

WrStatus wr_state_size(Instance *in, const char *call, void *state, size_t *size) {
    if (!in || !size) return WS_ERROR;
    if (!known_state(in, call, state)) return WS_ERROR;
    *size = sizeof(StateHeader) + in->dyn_size;
    return WS_OK;
}

WrStatus wr_serialize_state(Instance *in, const char *call, void *state, unsigned char *bytes, size_t size) {
    StateHeader head;
    if (!in || !bytes) return WS_ERROR;
    if (!known_state(in, call, state)) return WS_ERROR;
    if (size < sizeof head + in->dyn_size) {
        wr_say(in, WS_ERROR, "%s: the buffer holds %g bytes, the state needs %g", call,
            (double)size, (double)(sizeof head + in->dyn_size));
        return wr_failed(in);
    }
    head.magic = STATE_MAGIC;
    head.version = STATE_VERSION;
    head.size = in->dyn_size;
    memcpy(bytes, &head, sizeof head);
    memcpy(bytes + sizeof head, state, in->dyn_size);
    return WS_OK;
}

WrStatus wr_deserialize_state(Instance *in, const char *call, const unsigned char *bytes, size_t size,
                              void **state) {
    StateHeader head;
    unsigned char *copy;
    if (!in || !state || !bytes) return WS_ERROR;
    if (size != sizeof head + in->dyn_size) {
        wr_say(in, WS_ERROR, "%s: %g bytes are not a state of this FMU", call, (double)size);
        return wr_failed(in);
    }
    memcpy(&head, bytes, sizeof head);
    if (head.magic != STATE_MAGIC || head.version != STATE_VERSION || head.size != in->dyn_size) {
        wr_say(in, WS_ERROR, "%s: the bytes are not a state of this FMU", call);
        return wr_failed(in);
    }
    copy = new_state(in);
    if (!copy) {
        wr_say(in, WS_ERROR, "%s: out of memory", call);
        return WS_ERROR;
    }
    memcpy(copy, bytes + sizeof head, in->dyn_size);
    *state = copy;
    return WS_OK;
}
