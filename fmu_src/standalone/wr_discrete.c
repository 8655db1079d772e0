/*
 * The discretely supported track (issue 22) in the standalone Track.fmu and WheelRail.fmu:
 * track_model/discrete/moving.py's DiscreteMovingResponse on the data it steps, the ring's
 * modes (track_model/discrete/modal.py) as fmu_src/standalone_discrete.py writes them into
 * resources/ring.bin.  Contact i at X = x - a_i, in bay m = floor(X/d) at s = X - m d, element
 * e = min(int(s/h), n_el - 1) at xi = s - e h, the shape N = [1, xi, xi^2, xi^3] Hinv:
 *   input  conj(p_k) (N in[e])_k,   output p_k (N out[e])_k (out scaled by weight/n_bays),
 *   residual R = N res[e] N + the element's clamped-clamped compliance (cell._clamped),
 * p_k = roots[(j_k m) mod n_bays] the Bloch phase of bay m; the modes y_k' = lam_k y_k + f_k,
 * f_k = sum_i P_i in_ik, advanced exactly for f linear over a step (first-order hold,
 * wr_foh of wr_track.c: y(t+h) = E y + G0 f(t) + G1 f(t+h)); w_i = Re(sum_k out_ik y_k) + R_i P_i.
 *
 * ring.bin (little-endian): "WRRING01", int64 version, K, n_el, n_bays; float64 d, h, EI,
 * EI g (g the shear flexibility); then float64 arrays lam (K complex), j (K), Hinv (4x4),
 * res (n_el 4x4), in (n_el x 4 x K complex), out (the same), roots (n_bays complex).  Its
 * size, header and checksum (s1 = sum w, s2 = sum of the running s1 over its 64-bit words,
 * mod 2^64) must be the build's (wr_data.c).
 */
#include <complex.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "wr_discrete.h"
#include "wr_fmu.h"
#include "wr_track.h"

#define RING_MAGIC "WRRING01"
#define RING_VERSION 1
#define HEADER_WORDS 9 /* magic, 4 int64, 4 float64 */
/* Positions whose shapes are kept (a step's start and end), and step sizes whose FOH
 * coefficients are kept (steps are usually constant). */
#define N_SHAPES 2
#define N_STEPS 4
/* Bays whose Bloch phases are kept, per contact (a contact stays in a bay for many steps). */
#define BAYS_PER_CONTACT 2
/* Within this fraction of an element of a node the clamped compliance is 0 (cell._clamped). */
#define NODE_SLACK 1e-9
/* Longest resource path accepted. */
#define MAX_PATH 4096

typedef struct {
    long long bay;
    int used;
    double complex *p; /* K: exp(i q_k m d) of bay m */
} Phases;

typedef struct {
    double x;
    int used;
    double complex *inp, *out; /* n x K */
    double *R;                 /* n */
} Shapes;

struct WrRing {
    int K, n_el, n_bays, n;
    double d, h, EI, shear;
    double complex *lam, *inp, *out, *roots;
    double *bloch, *hinv, *res, *trailing;
    Shapes shapes[N_SHAPES];
    Phases *phases;
    int n_phases, next_shape, next_phase, n_steps, next_step;
    double step_h[N_STEPS];
    double complex *E[N_STEPS], *G0[N_STEPS], *G1[N_STEPS];
    double complex *f0, *f1; /* K */
};

int wr_ring_state_size(void) { return 1 + 2 * wr_discrete_n_modes; }

void wr_ring_free(WrRing *r) {
    if (!r) return;
    free(r->lam); free(r->inp); free(r->out); free(r->roots); free(r->bloch); free(r->hinv); free(r->res);
    free(r->trailing); free(r->f0); free(r->f1);
    for (int k = 0; k < N_SHAPES; k++) free(r->shapes[k].inp), free(r->shapes[k].out), free(r->shapes[k].R);
    for (int k = 0; r->phases && k < r->n_phases; k++) free(r->phases[k].p);
    free(r->phases);
    for (int k = 0; k < N_STEPS; k++) free(r->E[k]), free(r->G0[k]), free(r->G1[k]);
    free(r);
}

/* -- reading ring.bin ------------------------------------------------------------------- */
static int hex(int c) {
    return c >= '0' && c <= '9' ? c - '0' : c >= 'a' && c <= 'f' ? c - 'a' + 10 : c >= 'A' && c <= 'F' ? c - 'A' + 10
                                                                                                    : -1;
}

/* The file's path from the resource location: a file: URI (percent-decoded) or a folder. */
static int ring_path(const char *resources, char *path, char *msg) {
    const char *p = resources;
    size_t n = 0;
    int uri;
    if (!resources || !*resources) {
        snprintf(msg, WR_MSG, "no resource location given: the discrete track reads resources/%s", WR_RING_FILE);
        return 0;
    }
    uri = strncmp(p, "file:", 5) == 0;
    if (uri) {
        p += 5;
        if (strncmp(p, "//", 2) == 0) { /* file://host/path: only an empty host or localhost */
            p += 2;
            if (strncmp(p, "localhost", 9) == 0) p += 9;
            if (*p != '/') {
                snprintf(msg, WR_MSG, "resource location %.200s is not a local file: URI", resources);
                return 0;
            }
        }
    }
    for (; *p && n + 1 < MAX_PATH; p++) {
        if (uri && *p == '%' && hex(p[1]) >= 0 && hex(p[2]) >= 0) {
            path[n++] = (char)(16 * hex(p[1]) + hex(p[2]));
            p += 2;
        } else {
            path[n++] = *p;
        }
    }
    if (n + strlen(WR_RING_FILE) + 2 >= MAX_PATH) {
        snprintf(msg, WR_MSG, "resource location too long (%g characters)", (double)strlen(resources));
        return 0;
    }
    if (uri && n >= 3 && path[0] == '/' && path[2] == ':') { /* file:///C:/...: the drive's path */
        memmove(path, path + 1, n - 1);
        n--;
    }
    if (n == 0 || path[n - 1] != '/') path[n++] = '/';
    strcpy(path + n, WR_RING_FILE);
    return 1;
}

typedef struct {
    FILE *f;
    unsigned long long s1, s2;
} Reader;

/* n little-endian float64 words into to[] (the checksum updated); 0 on a short read. */
static int read_words(Reader *rd, void *to, size_t n) {
    unsigned char *bytes = to;
    if (fread(to, 8, n, rd->f) != n) return 0;
    for (size_t i = 0; i < n; i++) {
        unsigned long long w = 0;
        for (int b = 7; b >= 0; b--) w = (w << 8) | bytes[8 * i + (size_t)b];
        rd->s1 += w;
        rd->s2 += rd->s1;
    }
    return 1;
}

static int little_endian(void) {
    double one = 1.0;
    unsigned char b[8];
    memcpy(b, &one, 8);
    return b[7] == 0x3f && b[6] == 0xf0;
}

/* The header: sizes as the build's; d, h, EI, shear. */
static int read_header(Reader *rd, WrRing *r, const char *path, char *msg) {
    unsigned char head[8 * HEADER_WORDS];
    long long ints[4];
    double reals[4];
    if (!read_words(rd, head, HEADER_WORDS) || memcmp(head, RING_MAGIC, 8) != 0) {
        snprintf(msg, WR_MSG, "%.300s is not a ring file of wheelrail (wrong header): rebuild the FMU", path);
        return 0;
    }
    for (int i = 0; i < 4; i++) {
        unsigned long long w = 0;
        for (int b = 7; b >= 0; b--) w = (w << 8) | head[8 * (1 + i) + b];
        ints[i] = (long long)w;
        memcpy(&reals[i], head + 8 * (5 + i), 8);
    }
    if (ints[0] != RING_VERSION || ints[1] != wr_discrete_n_modes || ints[2] != wr_discrete_n_el
        || ints[3] != wr_discrete_n_bays) {
        snprintf(msg, WR_MSG, "%.300s is the ring of another build (version %lld, %lld modes, %lld elements, "
                 "%lld bays; this FMU's: %d, %d, %d, %d): rebuild the FMU", path, ints[0], ints[1], ints[2],
                 ints[3], RING_VERSION, wr_discrete_n_modes, wr_discrete_n_el, wr_discrete_n_bays);
        return 0;
    }
    r->d = reals[0], r->h = reals[1], r->EI = reals[2], r->shear = reals[3];
    return 1;
}

static long long file_words(int K, int n_el, int n_bays) {
    return HEADER_WORDS + 3LL * K + 16 + 16LL * n_el + 16LL * n_el * K + 2LL * n_bays;
}

static int read_ring(WrRing *r, const char *path, char *msg) {
    Reader rd = {NULL, 0, 0};
    size_t K = (size_t)r->K, ne = (size_t)r->n_el;
    long long words = file_words(r->K, r->n_el, r->n_bays), size;
    int ok;
    rd.f = fopen(path, "rb");
    if (!rd.f) {
        snprintf(msg, WR_MSG, "cannot open the discrete track's ring %.300s: rebuild the FMU", path);
        return 0;
    }
    ok = fseek(rd.f, 0, SEEK_END) == 0;
    size = ok ? (long long)ftell(rd.f) : -1;
    if (!ok || size != 8 * words || fseek(rd.f, 0, SEEK_SET) != 0) {
        snprintf(msg, WR_MSG, "%.300s has %lld bytes, this FMU's ring %lld: rebuild the FMU", path, size, 8 * words);
        fclose(rd.f);
        return 0;
    }
    ok = read_header(&rd, r, path, msg);
    if (ok) {
        ok = read_words(&rd, r->lam, 2 * K) && read_words(&rd, r->bloch, K) && read_words(&rd, r->hinv, 16)
             && read_words(&rd, r->res, 16 * ne) && read_words(&rd, r->inp, 8 * ne * K)
             && read_words(&rd, r->out, 8 * ne * K) && read_words(&rd, r->roots, 2 * (size_t)r->n_bays);
        if (!ok) snprintf(msg, WR_MSG, "cannot read %.300s", path);
        else if (rd.s1 != wr_discrete_sum1 || rd.s2 != wr_discrete_sum2) {
            snprintf(msg, WR_MSG, "%.300s does not match this FMU's checksum (corrupt, or another build's): "
                     "rebuild the FMU", path);
            ok = 0;
        }
    }
    fclose(rd.f);
    return ok;
}

static void *alloc(size_t n, size_t size, int *ok) {
    void *p = calloc(n ? n : 1, size);
    if (!p) *ok = 0;
    return p;
}

WrRing *wr_ring_load(const char *resources, int n, const double *trailing, char *msg) {
    char path[MAX_PATH + 16];
    WrRing *r;
    int ok = 1;
    size_t K = (size_t)wr_discrete_n_modes, ne = (size_t)wr_discrete_n_el;
    if (!little_endian()) {
        snprintf(msg, WR_MSG, "the discrete track's ring file is little-endian float64; this platform is not");
        return NULL;
    }
    if (!ring_path(resources, path, msg)) return NULL;
    r = calloc(1, sizeof *r);
    if (!r) {
        snprintf(msg, WR_MSG, "out of memory");
        return NULL;
    }
    r->K = wr_discrete_n_modes, r->n_el = wr_discrete_n_el, r->n_bays = wr_discrete_n_bays, r->n = n;
    r->lam = alloc(K, sizeof(double complex), &ok);
    r->bloch = alloc(K, sizeof(double), &ok);
    r->hinv = alloc(16, sizeof(double), &ok);
    r->res = alloc(16 * ne, sizeof(double), &ok);
    r->inp = alloc(4 * ne * K, sizeof(double complex), &ok);
    r->out = alloc(4 * ne * K, sizeof(double complex), &ok);
    r->roots = alloc((size_t)r->n_bays, sizeof(double complex), &ok);
    r->trailing = alloc((size_t)n, sizeof(double), &ok);
    r->f0 = alloc(K, sizeof(double complex), &ok);
    r->f1 = alloc(K, sizeof(double complex), &ok);
    for (int k = 0; k < N_SHAPES; k++) {
        r->shapes[k].inp = alloc((size_t)n * K, sizeof(double complex), &ok);
        r->shapes[k].out = alloc((size_t)n * K, sizeof(double complex), &ok);
        r->shapes[k].R = alloc((size_t)n, sizeof(double), &ok);
    }
    r->n_phases = BAYS_PER_CONTACT * n;
    r->phases = alloc((size_t)r->n_phases, sizeof(Phases), &ok);
    for (int k = 0; ok && k < r->n_phases; k++) r->phases[k].p = alloc(K, sizeof(double complex), &ok);
    for (int k = 0; k < N_STEPS; k++) {
        r->E[k] = alloc(K, sizeof(double complex), &ok);
        r->G0[k] = alloc(K, sizeof(double complex), &ok);
        r->G1[k] = alloc(K, sizeof(double complex), &ok);
    }
    if (!ok) snprintf(msg, WR_MSG, "out of memory for the discrete track's ring (%g modes)", (double)K);
    if (ok) {
        memcpy(r->trailing, trailing, sizeof(double) * (size_t)n);
        ok = read_ring(r, path, msg);
    }
    if (!ok) {
        wr_ring_free(r);
        return NULL;
    }
    return r;
}

/* -- the shapes at a position ------------------------------------------------------------- */
/* cell._clamped: the static self-compliance [m/N] at a in [0, h] of an element clamped at both ends. */
static double clamped(double EI, double g, double h, double a) {
    double b = h - a, phi_a, phi_b, ka, kb, d00, d01, d11;
    if (!(NODE_SLACK * h < a && a < (1.0 - NODE_SLACK) * h)) return 0.0;
    phi_a = 12.0 * g / (a * a), phi_b = 12.0 * g / (b * b);
    ka = EI / ((1.0 + phi_a) * pow(a, 3.0)), kb = EI / ((1.0 + phi_b) * pow(b, 3.0)); /* a**3 */
    d00 = 12.0 * (ka + kb);
    d01 = 6.0 * (kb * b - ka * a);
    d11 = ka * (4.0 + phi_a) * a * a + kb * (4.0 + phi_b) * b * b;
    return d11 / (d00 * d11 - d01 * d01);
}

/* The Bloch phases of bay m, roots[(j_k m) mod n_bays] (moving.py's _phases), kept for the
 * last few bays. */
static const double complex *phases_of(WrRing *r, long long bay) {
    long long nb = r->n_bays;
    Phases *ph;
    for (int k = 0; k < r->n_phases; k++)
        if (r->phases[k].used && r->phases[k].bay == bay) return r->phases[k].p;
    ph = &r->phases[r->next_phase];
    r->next_phase = (r->next_phase + 1) % r->n_phases;
    for (int k = 0; k < r->K; k++) {
        long long q = ((long long)r->bloch[k] * bay) % nb;
        ph->p[k] = r->roots[q < 0 ? q + nb : q];
    }
    ph->bay = bay;
    ph->used = 1;
    return ph->p;
}

/* The shapes with contact 1 at x (moving.py's _shapes), kept for the last N_SHAPES positions. */
static const Shapes *shapes_at(WrRing *r, double x) {
    Shapes *sh;
    size_t K = (size_t)r->K;
    for (int k = 0; k < N_SHAPES; k++)
        if (r->shapes[k].used && r->shapes[k].x == x) return &r->shapes[k];
    sh = &r->shapes[r->next_shape];
    r->next_shape = (r->next_shape + 1) % N_SHAPES;
    for (int i = 0; i < r->n; i++) {
        double X = x - r->trailing[i], m = floor(X / r->d), s = X - m * r->d, xi, N[4], pw[4], NR[4], R = 0.0;
        int e = (int)(s / r->h);
        const double complex *p = phases_of(r, (long long)m);
        if (e > r->n_el - 1) e = r->n_el - 1;
        xi = s - e * r->h;
        pw[0] = 1.0, pw[1] = xi, pw[2] = xi * xi, pw[3] = pow(xi, 3.0); /* Python's xi**3 */
        for (int b = 0; b < 4; b++) {
            N[b] = 0.0;
            for (int a = 0; a < 4; a++) N[b] += pw[a] * r->hinv[4 * a + b];
        }
        for (int b = 0; b < 4; b++) {
            NR[b] = 0.0;
            for (int a = 0; a < 4; a++) NR[b] += N[a] * r->res[16 * e + 4 * a + b];
            R += NR[b] * N[b];
        }
        sh->R[i] = R + clamped(r->EI, r->shear, r->h, xi);
        const double *in_e = (const double *)(r->inp + (size_t)e * 4 * K);
        const double *out_e = (const double *)(r->out + (size_t)e * 4 * K), *pk = (const double *)p;
        double *to_in = (double *)(sh->inp + (size_t)i * K), *to_out = (double *)(sh->out + (size_t)i * K);
        size_t K2 = 2 * K;
        for (size_t k = 0; k < K; k++) { /* real arithmetic, as C's complex product without its NaN checks */
            size_t re = 2 * k, im = re + 1;
            double ir = N[0] * in_e[re] + N[1] * in_e[K2 + re] + N[2] * in_e[2 * K2 + re] + N[3] * in_e[3 * K2 + re];
            double ii = N[0] * in_e[im] + N[1] * in_e[K2 + im] + N[2] * in_e[2 * K2 + im] + N[3] * in_e[3 * K2 + im];
            double orr = N[0] * out_e[re] + N[1] * out_e[K2 + re] + N[2] * out_e[2 * K2 + re] + N[3] * out_e[3 * K2 + re];
            double oi = N[0] * out_e[im] + N[1] * out_e[K2 + im] + N[2] * out_e[2 * K2 + im] + N[3] * out_e[3 * K2 + im];
            to_in[re] = pk[re] * ir + pk[im] * ii; /* conj(p) (ir + i ii) */
            to_in[im] = pk[re] * ii - pk[im] * ir;
            to_out[re] = pk[re] * orr - pk[im] * oi; /* p (orr + i oi) */
            to_out[im] = pk[re] * oi + pk[im] * orr;
        }
    }
    sh->x = x;
    sh->used = 1;
    return sh;
}

/* f = sum_i P_i in_i (K). */
static void force(const WrRing *r, const Shapes *sh, const double *P, double complex *f) {
    size_t K = (size_t)r->K;
    for (size_t k = 0; k < K; k++) f[k] = P[0] * sh->inp[k];
    for (int i = 1; i < r->n; i++)
        for (size_t k = 0; k < K; k++) f[k] += P[i] * sh->inp[(size_t)i * K + k];
}

/* The cache slot of step h: E, G0, G1 of every mode. */
static int steps_of(WrRing *r, double h) {
    int k;
    for (k = 0; k < r->n_steps; k++)
        if (r->step_h[k] == h) return k;
    k = r->n_steps < N_STEPS ? r->n_steps++ : (r->next_step++ % N_STEPS);
    r->step_h[k] = h;
    for (int j = 0; j < r->K; j++) wr_foh(r->lam[j], h, &r->E[k][j], &r->G0[k][j], &r->G1[k][j]);
    return k;
}

static void set_mode(double *rs, size_t k, double complex z) { memcpy(rs + 1 + 2 * k, &z, sizeof z); }

/* Re sum_k out_k y_k over K complex numbers stored as (re, im) pairs. */
static double dot_re(const double *out, const double *y, size_t K) {
    double acc = 0.0;
    for (size_t k = 0; k < K; k++) acc += out[2 * k] * y[2 * k] - out[2 * k + 1] * y[2 * k + 1];
    return acc;
}

/* -- the model ---------------------------------------------------------------------------- */
void wr_ring_initial(WrRing *r, double x0, int preload, const double *P, double *rs) {
    size_t K = (size_t)r->K;
    rs[0] = x0;
    if (!preload) {
        memset(rs + 1, 0, sizeof(double) * 2 * K);
        return;
    }
    force(r, shapes_at(r, x0), P, r->f0);
    for (size_t k = 0; k < K; k++) set_mode(rs, k, -r->f0[k] / r->lam[k]);
}

void wr_ring_advance(WrRing *r, const double *rs0, double v, const double *P_start, const double *P_end,
                     double h, double *rs1) {
    size_t K = (size_t)r->K;
    int s = steps_of(r, h);
    double x = rs0[0], x1 = x + v * h;
    const double *E = (const double *)r->E[s], *G0 = (const double *)r->G0[s], *G1 = (const double *)r->G1[s];
    const double *f0 = (const double *)r->f0, *f1 = (const double *)r->f1, *y = rs0 + 1;
    double *to = rs1 + 1;
    force(r, shapes_at(r, x), P_start, r->f0);
    force(r, shapes_at(r, x1), P_end, r->f1);
    for (size_t k = 0; k < K; k++) { /* E y + G0 f0 + G1 f1 in real arithmetic (C's complex product) */
        size_t re = 2 * k, im = re + 1;
        double a = E[re] * y[re] - E[im] * y[im], b = E[re] * y[im] + E[im] * y[re];
        a += G0[re] * f0[re] - G0[im] * f0[im], b += G0[re] * f0[im] + G0[im] * f0[re];
        to[re] = a + (G1[re] * f1[re] - G1[im] * f1[im]);
        to[im] = b + (G1[re] * f1[im] + G1[im] * f1[re]);
    }
    rs1[0] = x1;
}

void wr_ring_deflections(WrRing *r, const double *rs, const double *P, double *w0) {
    size_t K = (size_t)r->K;
    const Shapes *sh = shapes_at(r, rs[0]);
    for (int i = 0; i < r->n; i++) w0[i] = dot_re((const double *)(sh->out + (size_t)i * K), rs + 1, K) + sh->R[i] * P[i];
}

void wr_ring_step_response(WrRing *r, const double *rs0, double v, double h, double *A, double *R,
                           size_t stride) {
    size_t K = (size_t)r->K;
    int s = steps_of(r, h), n = r->n;
    const Shapes *sh = shapes_at(r, rs0[0] + v * h);
    const double *G1 = (const double *)r->G1[s];
    for (int j = 0; j < n; j++) {
        double *Rj = R + (size_t)j * stride, *y = Rj + 1;
        const double *in = (const double *)(sh->inp + (size_t)j * K);
        Rj[0] = 0.0;
        for (size_t k = 0; k < K; k++) { /* G1 in_j */
            size_t re = 2 * k, im = re + 1;
            y[re] = G1[re] * in[re] - G1[im] * in[im];
            y[im] = G1[re] * in[im] + G1[im] * in[re];
        }
        for (int i = 0; i < n; i++) A[i * n + j] = dot_re((const double *)(sh->out + (size_t)i * K), y, K)
                                                   + (i == j ? sh->R[i] : 0.0);
    }
}
