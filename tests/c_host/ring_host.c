/* Runs wheelrail/io/native/ring_recurrence.c's wr_ring_steps outside Python (for the sanitizers:
 * tests/test_ring_recurrence.py compiles both with -fsanitize=address,undefined).
 *
 *   ring_host INPUT OUTPUT BLOCK
 *
 * INPUT: int64 n_k, n_c, n_rows, n_sizes, n_t, refresh_every; then float64 Ea_re, Ea_im (n_c x n_k),
 * coef (n_sizes x 14 x n_k), lam_im (n_k), W_re, W_im, WK_re, WK_im (n_rows x n_k), the initial
 * state (8 x n_k), P (n_t x n_c), t (n_t); int64 step_of (n_t).  The history goes through in
 * calls of BLOCK samples, each with its own heap buffers (so a read past one is caught).
 * OUTPUT: float64 out (n_t x n_rows).  Exit 0, or 1 with a message on bad input. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void wr_ring_steps(long n_k, long n_c, long n_rows, const double *Ea_re, const double *Ea_im, const double *coef,
                   const double *lam_im, const double *W_re, const double *W_im, const double *WK_re,
                   const double *WK_im, double *state, long n_steps, const double *P, const int64_t *step_of,
                   const double *t, long first, long refresh_every, double *out);

static void *read_array(FILE *f, size_t count, size_t size)
{
    void *p = malloc(count * size > 0 ? count * size : 1);
    if (!p || fread(p, size, count, f) != count) {
        fprintf(stderr, "ring_host: short input\n");
        exit(1);
    }
    return p;
}

static void *copy(const void *src, size_t bytes)
{
    void *p = malloc(bytes > 0 ? bytes : 1);
    if (!p) {
        fprintf(stderr, "ring_host: out of memory\n");
        exit(1);
    }
    memcpy(p, src, bytes);
    return p;
}

int main(int argc, char **argv)
{
    if (argc != 4) {
        fprintf(stderr, "usage: ring_host INPUT OUTPUT BLOCK\n");
        return 2;
    }
    FILE *f = fopen(argv[1], "rb");
    if (!f) {
        fprintf(stderr, "ring_host: cannot open %s\n", argv[1]);
        return 1;
    }
    int64_t *h = read_array(f, 6, sizeof(int64_t));
    long n_k = (long)h[0], n_c = (long)h[1], n_rows = (long)h[2], n_sizes = (long)h[3], n_t = (long)h[4];
    long refresh = (long)h[5], block = atol(argv[3]);
    double *Ea_re = read_array(f, (size_t)(n_c * n_k), 8), *Ea_im = read_array(f, (size_t)(n_c * n_k), 8);
    double *coef = read_array(f, (size_t)(n_sizes * 14 * n_k), 8), *lam_im = read_array(f, (size_t)n_k, 8);
    double *W_re = read_array(f, (size_t)(n_rows * n_k), 8), *W_im = read_array(f, (size_t)(n_rows * n_k), 8);
    double *WK_re = read_array(f, (size_t)(n_rows * n_k), 8), *WK_im = read_array(f, (size_t)(n_rows * n_k), 8);
    double *state = read_array(f, (size_t)(8 * n_k), 8), *P = read_array(f, (size_t)(n_t * n_c), 8);
    double *t = read_array(f, (size_t)n_t, 8);
    int64_t *step_of = read_array(f, (size_t)n_t, sizeof(int64_t));
    fclose(f);
    double *out = malloc((size_t)(n_t * n_rows) * 8 + 1);
    if (!out || block < 1) {
        fprintf(stderr, "ring_host: bad block or out of memory\n");
        return 1;
    }
    for (long b0 = 0; b0 < n_t; b0 += block) {
        long n = n_t - b0 < block ? n_t - b0 : block;
        double *Pb = copy(P + b0 * n_c, (size_t)(n * n_c) * 8), *tb = copy(t + b0, (size_t)n * 8);
        int64_t *sb = copy(step_of + b0, (size_t)n * sizeof(int64_t));
        double *ob = malloc((size_t)(n * n_rows) * 8 + 1);
        if (!ob) {
            fprintf(stderr, "ring_host: out of memory\n");
            return 1;
        }
        wr_ring_steps(n_k, n_c, n_rows, Ea_re, Ea_im, coef, lam_im, W_re, W_im, WK_re, WK_im, state, n, Pb, sb, tb,
                      b0, refresh, ob);
        memcpy(out + b0 * n_rows, ob, (size_t)(n * n_rows) * 8);
        free(Pb);
        free(tb);
        free(sb);
        free(ob);
    }
    FILE *g = fopen(argv[2], "wb");
    if (!g || fwrite(out, 8, (size_t)(n_t * n_rows), g) != (size_t)(n_t * n_rows)) {
        fprintf(stderr, "ring_host: cannot write %s\n", argv[2]);
        return 1;
    }
    fclose(g);
    free(h);
    free(Ea_re);
    free(Ea_im);
    free(coef);
    free(lam_im);
    free(W_re);
    free(W_im);
    free(WK_re);
    free(WK_im);
    free(state);
    free(P);
    free(t);
    free(step_of);
    free(out);
    return 0;
}
