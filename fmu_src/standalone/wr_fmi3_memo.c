/*
 * The FMI 3.0 layer's memos and buffers (wr_fmi3_memo.h): a call's value references checked once
 * (wr3_rows_of), the rows of their elements gathered and each one's place in the instance
 * resolved (wr_slot), kept for the last set and the last N_GETS different gets.
 */
#include <stdlib.h>
#include <string.h>

#include "wr_fmi3_memo.h"

long wr3_rows_of(Instance *in, const char *call, const fmi3ValueReference vr[], size_t n, size_t n_values,
                 int want) {
    size_t total = 0;
    for (size_t k = 0; k < n; k++) {
        const Wr3Var *v = vr[k] < (fmi3ValueReference)wr3_n_vars ? &wr3_vars[vr[k]] : NULL;
        if (!v || v->type != want) {
            wr_say(in, WS_ERROR, "%s: no variable of this type with value reference %u", call, (unsigned)vr[k]);
            return -1;
        }
        total += v->kind == WR3_ROWS ? (size_t)v->count : 1;
    }
    if (total != n_values) {
        wr_say(in, WS_ERROR, "%s: nValues is %g, but the value references have %g elements", call,
               (double)n_values, (double)total);
        return -1;
    }
    return (long)total;
}

/* *p grown to hold n items of `size` bytes (*cap items now); 0 (logged) if memory runs out. */
static int grow(Instance *in, const char *call, void **p, size_t *cap, size_t n, size_t size) {
    void *grown;
    if (n <= *cap) return 1;
    if (!(grown = realloc(*p, n * size))) {
        wr_say(in, WS_ERROR, "%s: out of memory for %g values", call, (double)n);
        return 0;
    }
    *p = grown;
    *cap = n;
    return 1;
}

Buffers *wr3_buffers(Instance *in, const char *call, size_t n) {
    Buffers *b = in->layer;
    void *store = b->values;
    int ok = grow(in, call, &store, &b->cap, n, sizeof *b->values);
    b->values = store;
    return ok ? b : NULL;
}

const Memo *wr3_memo_make(Instance *in, Memo *mm, const char *call, const fmi3ValueReference vr[], size_t n,
                          size_t n_values, int want) {
    mm->valid = 0;
    if (wr3_rows_of(in, call, vr, n, n_values, want) < 0) return NULL;
    void *vr_store = mm->vr, *rows_store = mm->rows, *slots_store = mm->slots;
    int ok = grow(in, call, &vr_store, &mm->cap_vr, n, sizeof *mm->vr) &&
             grow(in, call, &rows_store, &mm->cap_rows, n_values, sizeof *mm->rows) &&
             grow(in, call, &slots_store, &mm->cap_slots, n_values, sizeof *mm->slots);
    mm->vr = vr_store;
    mm->rows = rows_store;
    mm->slots = slots_store;
    if (!ok) return NULL;
    mm->m = 0;
    mm->identity = 1;
    for (size_t k = 0; k < n; k++) {
        const Wr3Var *v = &wr3_vars[vr[k]];
        if (v->kind == WR3_ROWS)
            for (int i = 0; i < v->count; i++, mm->m++) {
                mm->rows[mm->m] = (unsigned)(v->first + i);
                mm->slots[mm->m] = wr_slot(in, mm->rows[mm->m]);
            }
        else
            mm->identity = 0;
    }
    if (n > 0) memcpy(mm->vr, vr, n * sizeof *vr);
    mm->n = n;
    mm->n_values = n_values;
    mm->want = want;
    mm->valid = 1;
    return mm;
}

void wr3_free_layer(Instance *in) {
    Buffers *b = in ? in->layer : NULL;
    if (!b) return;
    for (int k = 0; k < N_GETS; k++) free(b->get[k].vr), free(b->get[k].rows), free(b->get[k].slots);
    free(b->values), free(b->set.vr), free(b->set.rows), free(b->set.slots);
}
