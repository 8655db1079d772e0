/*
 * The FMI 3.0 layer's memos (wr_fmi3_memo.c): the value references of recent calls, checked
 * once, with each element's row of wr_vars and its place in the instance, and the layer's
 * buffers (in->layer) that hold them.  wr_fmi3.c's every-step calls compare a call's
 * references with a memo's (wr3_same_references) and read or write by its rows and slots.
 */
#ifndef WR_FMI3_MEMO_H
#define WR_FMI3_MEMO_H

#include <stddef.h>

#include "wr_fmi3.h"
#include "wr_instance.h"

/* The references of a recent get, or of the last set, and their rows, validated: a master asks
 * for the same few sets of references every step (the coupling's outputs, then the recorded
 * ones), so a repeated call skips rows_of and the gathering. */
typedef struct {
    int valid, want, identity; /* identity: no `time` among them (the elements are the rows' values) */
    size_t n, n_values, m;     /* references, elements, rows */
    size_t cap_vr, cap_rows, cap_slots;
    fmi3ValueReference *vr;
    unsigned *rows;
    int *slots;                /* each row's place in the instance (wr_slot) */
} Memo;

/* Gets whose references are remembered: the last N_GETS different ones. */
#define N_GETS 4

/* The layer's buffers (in->layer): the values of one call, grown to its nValues; the memos
 * (gets: the slot the next new one takes is `next`, round robin). */
typedef struct {
    size_t cap;
    double *values;
    Memo get[N_GETS], set;
    int next;
} Buffers;

/* Whether the memo holds these references (of type `want`, nValues elements). */
static inline int wr3_same_references(const Memo *mm, const fmi3ValueReference vr[], size_t n, size_t n_values,
                                      int want) {
    if (!mm->valid || mm->want != want || mm->n != n || mm->n_values != n_values) return 0;
    for (size_t k = 0; k < n; k++)
        if (mm->vr[k] != vr[k]) return 0;
    return 1;
}

/* The number of elements of the value references vr[0..n-1] of type `want`; -1 (logged) if a
 * reference is unknown, of another type, or the elements are not nValues. */
long wr3_rows_of(Instance *in, const char *call, const fmi3ValueReference vr[], size_t n, size_t n_values, int want);
/* The layer's buffers with room for n values; NULL (logged) if memory runs out. */
Buffers *wr3_buffers(Instance *in, const char *call, size_t n);
/* A new memo of vr[0..n-1] in *mm (wr3_rows_of's checks, the rows gathered, their slots
 * resolved); NULL (logged) if the references are wrong or memory runs out. */
const Memo *wr3_memo_make(Instance *in, Memo *mm, const char *call, const fmi3ValueReference vr[], size_t n,
                          size_t n_values, int want);

/* The memo of a set of vr[0..n-1] (the one set memo): *hit = 1 if it holds them already, else
 * made now; NULL (logged) if the references are wrong or memory runs out.  Inline: a
 * master's every-step set is the comparison alone. */
static inline const Memo *wr3_set_memo(Instance *in, const char *call, const fmi3ValueReference vr[], size_t n,
                                       size_t n_values, int want, int *hit) {
    Memo *mm = &((Buffers *)in->layer)->set;
    *hit = wr3_same_references(mm, vr, n, n_values, want);
    return *hit ? mm : wr3_memo_make(in, mm, call, vr, n, n_values, want);
}

/* The memo of a get of vr[0..n-1]: a remembered one, else made now in the next slot; NULL
 * (logged) if the references are wrong or memory runs out.  Inline, as wr3_set_memo. */
static inline const Memo *wr3_get_memo(Instance *in, const char *call, const fmi3ValueReference vr[], size_t n,
                                       size_t n_values, int want) {
    Buffers *b = in->layer;
    Memo *mm = &b->get[b->next];
    for (int k = 0; k < N_GETS; k++)
        if (wr3_same_references(&b->get[k], vr, n, n_values, want)) return &b->get[k];
    b->next = (b->next + 1) % N_GETS;
    return wr3_memo_make(in, mm, call, vr, n, n_values, want);
}

/* Free what the layer's buffers hold (not the buffers themselves). */
void wr3_free_layer(Instance *in);

#endif /* WR_FMI3_MEMO_H */
