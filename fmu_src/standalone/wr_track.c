/*
 * Track.fmu's model, as track_model/track.py: the rail deflections w0_i under the n moving
 * wheels, quasi-static (Eq. 5, w0 = A P with A_ij = alpha(0; v, a_j - a_i); one contact:
 * alpha(0; v)) or dynamic (the pole-residue realisation: one contact,
 * track_model/realisation.py; several, the per-offset fits of track_model/multi_contact.py,
 * every kept pair (i, j) carrying the modes of its offset driven by P_j).  Each mode
 * x' = p x + P_src is advanced exactly for P linear over a step (first-order hold,
 * track_model/pole_residue.foh_coefficients: x(t+h) = E x + G0 P_start + G1 P_end,
 * E = e^z, G0 = h (phi1 - phi2)(z), G1 = h phi2(z), z = p h), P_start the previous accepted
 * force ("linear") or P_end ("end"); w0_dst = sum Re(w x), w = mult r.  The fits (poles,
 * weights, source and receiver contacts) are computed by the Python builder and compiled in
 * (wr_data.c); what would change them (v, the track parameters, a[i]) is fixed at build time.
 * The irregularities under the wheels: wr_irregularity.c.  The discretely supported track
 * (track_model = "discrete"): the ring's modes of wr_discrete.c, read from the FMU's
 * resources at instantiation, wheel 1 at bay_x0 past a sleeper at t = 0.
 *
 * State: [t, P_1..P_n, Re x_1, Im x_1, ..., Re x_m, Im x_m, W_1..W_n] (W_i = sum Re(w x) over
 * the modes received by contact i, in their order: summed as each step makes the modes, so the
 * outputs read w0 and a step's loop does the sums alongside its products); the quasi-static
 * track: [t, P_1..P_n]; the discrete track: [t, P_1..P_n, the ring's state (wr_discrete.h)].
 */
#include <complex.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "wr_discrete.h"
#include "wr_track.h"

/* Generated (wr_data.c): the rail response of the build. */
extern const double wr_track_A[];            /* n x n quasi-static compliance [m/N], row-major */
extern const int wr_track_n_poles;           /* 0: quasi-static */
extern const double wr_track_poles[];        /* re, im pairs [rad/s] */
extern const double wr_track_weights[];      /* re, im pairs: mult r [m/(N s)] */
extern const int wr_track_src[];             /* the contact whose force drives the mode */
extern const int wr_track_dst[];             /* the contact whose deflection it adds to */

/* Steps whose coefficients are kept (steps are usually constant). */
#define N_CACHED 4
/* |z| below which phi1, phi2 come from their Taylor series (as pole_residue.phi12). */
#define PHI_SMALL 0.5
#define PHI_TERMS 20

typedef struct {
    double h[N_CACHED];
    /* per step, mode j's E as Ea = (Re E, Re E) and Eb = (-Im E, Im E), G0 and G1 as (re, im), at
     * [2j], [2j + 1]: a mode's two parts are the same operations on (Re x, Im x) and (Im x, Re x) */
    double *Ea[N_CACHED], *Eb[N_CACHED], *G0[N_CACHED], *G1[N_CACHED];
    double *wv; /* (Re w, -Im w) of each mode: Re(w x) = Re w Re x + (-Im w) Im x */
    int n, next;
    int iinit, ihold, ix0;
    WrIrregularity irr;
    WrRing *ring; /* the discrete track's modes (NULL: a continuous track) */
    double *P_start;
    /* the modes in runs of one source and one receiver contact (n_run of them: modes run[r] to
     * run[r + 1] - 1): a run's force, and its sum, is one value */
    int *run, n_run;
} Work;

int wr_track_discrete(void) { return wr_discrete_n_modes > 0; }

static int state_size(void) {
    if (wr_track_discrete()) return 1 + wr_track_n + wr_ring_state_size();
    return 1 + wr_track_n + (wr_track_n_poles > 0 ? 2 * wr_track_n_poles + wr_track_n : 0);
}

static void destroy(void *work) {
    Work *w = work;
    if (!w) return;
    for (int k = 0; k < N_CACHED; k++) free(w->Ea[k]), free(w->Eb[k]), free(w->G0[k]), free(w->G1[k]);
    free(w->wv);
    wr_irregularity_free(&w->irr);
    wr_ring_free(w->ring);
    free(w->P_start);
    free(w->run);
    free(w);
}

/* The runs of modes with one source and one receiver contact: their starts, then m; how many. */
static int runs(int m, int *start) {
    int n = 0;
    for (int j = 0; j < m; j++)
        if (j == 0 || wr_track_src[j] != wr_track_src[j - 1] || wr_track_dst[j] != wr_track_dst[j - 1]) start[n++] = j;
    start[n] = m;
    return n;
}

static void *create(const WrVar *vars, int n_vars, const char *resources, char *msg) {
    Work *w = calloc(1, sizeof *w);
    size_t n = (size_t)(wr_track_n_poles > 0 ? wr_track_n_poles : 1);
    int ok;
    if (!w) return NULL;
    ok = wr_irregularity_init(&w->irr, vars, n_vars);
    w->P_start = calloc((size_t)wr_track_n, sizeof(double));
    w->run = calloc(n + 1, sizeof(int));
    ok = ok && w->P_start && w->run;
    if (ok) w->n_run = runs(wr_track_n_poles, w->run);
    if (ok && wr_track_discrete() && !(w->ring = wr_ring_load(resources, wr_track_n, wr_track_trailing, msg))) {
        destroy(w);
        return NULL;
    }
    for (int k = 0; k < N_CACHED; k++) {
        w->Ea[k] = calloc(2 * n, sizeof(double));
        w->Eb[k] = calloc(2 * n, sizeof(double));
        w->G0[k] = calloc(2 * n, sizeof(double));
        w->G1[k] = calloc(2 * n, sizeof(double));
        ok = ok && w->Ea[k] && w->Eb[k] && w->G0[k] && w->G1[k];
    }
    ok = ok && (w->wv = calloc(2 * n, sizeof(double)));
    for (int j = 0; ok && j < wr_track_n_poles; j++)
        w->wv[2 * j] = wr_track_weights[2 * j], w->wv[2 * j + 1] = -wr_track_weights[2 * j + 1];
    if (!ok) {
        destroy(w);
        return NULL;
    }
    w->iinit = wr_index_in(vars, n_vars, "initial");
    w->ihold = wr_index_in(vars, n_vars, "hold");
    w->ix0 = wr_index_in(vars, n_vars, "bay_x0");
    return w;
}

static int check(const WrModelArgs *m, char *msg) {
    const Work *w = m->work;
    if (w->ring && !isfinite(m->values[w->ix0])) {
        snprintf(msg, WR_MSG, "`bay_x0` must be a finite position in m past a sleeper, got %g", m->values[w->ix0]);
        return WR_FAILED;
    }
    return wr_irregularity_check(m->values, &w->irr, msg);
}

/* re + i im (C99 has no CMPLX; a complex is laid out as an array of two). */
static double complex cmplx(double re, double im) {
    double complex z;
    ((double *)&z)[0] = re;
    ((double *)&z)[1] = im;
    return z;
}

static double complex pole(int j) { return cmplx(wr_track_poles[2 * j], wr_track_poles[2 * j + 1]); }

static void set_mode(double *s, int j, double complex x) {
    double *to = s + 1 + wr_track_n + 2 * j;
    to[0] = creal(x);
    to[1] = cimag(x);
}

/* Mode j's part of w0 at its receiver: Re(w x) = Re w Re x - Im w Im x, as Re w Re x + (-Im w) Im x
 * (the same bits). */
static double part(const Work *w, int j, double re, double im) { return w->wv[2 * j] * re + w->wv[2 * j + 1] * im; }

static int initial(const WrModelArgs *m, const double *u, double *s, char *msg) {
    const Work *w = m->work;
    int preload = (int)m->values[w->iinit] == 1; /* "static": the steady state under P */
    const double *x = s + 1 + wr_track_n;
    double *W = s + 1 + wr_track_n + 2 * wr_track_n_poles;
    (void)msg;
    s[0] = 0.0;
    for (int i = 0; i < wr_track_n; i++) s[1 + i] = u[i];
    if (w->ring) wr_ring_initial(w->ring, m->values[w->ix0], preload, u, s + 1 + wr_track_n);
    if (wr_track_n_poles == 0) return WR_OK;
    for (int j = 0; j < wr_track_n_poles; j++)
        set_mode(s, j, preload ? -u[wr_track_src[j]] / pole(j) : 0.0);
    for (int i = 0; i < wr_track_n; i++) W[i] = 0.0;
    for (int r = 0; r < w->n_run; r++) { /* as advance sums them */
        int dst = wr_track_dst[w->run[r]];
        double acc = W[dst];
        for (int j = w->run[r]; j < w->run[r + 1]; j++) acc += part(w, j, x[2 * j], x[2 * j + 1]);
        W[dst] = acc;
    }
    return WR_OK;
}

/* phi1 = (e^z - 1)/z, phi2 = (e^z - 1 - z)/z^2 (Taylor series for |z| < PHI_SMALL). */
static void phi12(double complex z, double complex *p1, double complex *p2) {
    if (cabs(z) < PHI_SMALL) {
        double complex t1 = 1.0, t2 = 0.5;
        *p1 = 0.0;
        *p2 = 0.0;
        for (int j = 0; j < PHI_TERMS; j++) {
            *p1 += t1;
            *p2 += t2;
            t1 = t1 * z / (j + 2);
            t2 = t2 * z / (j + 3);
        }
        return;
    }
    double complex e = cexp(z);
    *p1 = (e - 1.0) / z;
    *p2 = (e - 1.0 - z) / (z * z);
}

void wr_foh(double complex p, double h, double complex *E, double complex *G0, double complex *G1) {
    double complex z = p * h, p1, p2;
    phi12(z, &p1, &p2);
    *E = cexp(z);
    *G0 = h * (p1 - p2);
    *G1 = h * p2;
}

/* The cache slot of step h, computing (E, G0, G1) with x(t+h) = E x + G0 P_start + G1 P_end. */
static int coefficients(Work *w, double h) {
    for (int k = 0; k < w->n; k++)
        if (w->h[k] == h) return k;
    int k = w->n < N_CACHED ? w->n++ : (w->next++ % N_CACHED);
    w->h[k] = h;
    for (int j = 0; j < wr_track_n_poles; j++) {
        double complex E, G0, G1;
        wr_foh(pole(j), h, &E, &G0, &G1);
        w->Ea[k][2 * j] = w->Ea[k][2 * j + 1] = creal(E);
        w->Eb[k][2 * j] = -cimag(E), w->Eb[k][2 * j + 1] = cimag(E);
        w->G0[k][2 * j] = creal(G0), w->G0[k][2 * j + 1] = cimag(G0);
        w->G1[k][2 * j] = creal(G1), w->G1[k][2 * j + 1] = cimag(G1);
    }
    return k;
}

/* Modes j0..j1-1 of one source and receiver a step on (x0 to x1, as advance says); acc plus their
 * parts of w0 in their order.  G1 NULL: P_end = 0 (inlined with a constant G1, the compiler
 * leaves its terms out). */
static inline double run_step(const Work *w, int j0, int j1, const double *Ea, const double *Eb, const double *G0,
                              const double *G1, double P_start, double P_end, const double *x0, double *x1,
                              double acc) {
    for (int j = j0; j < j1; j++) {
        double re = x0[2 * j], im = x0[2 * j + 1];
        double re1 = Ea[2 * j] * re + Eb[2 * j] * im + G0[2 * j] * P_start;
        double im1 = Ea[2 * j + 1] * im + Eb[2 * j + 1] * re + G0[2 * j + 1] * P_start;
        if (G1) re1 += G1[2 * j] * P_end, im1 += G1[2 * j + 1] * P_end;
        x1[2 * j] = re1;
        x1[2 * j + 1] = im1;
        acc += part(w, j, re1, im1);
    }
    return acc;
}

static int advance(const WrModelArgs *m, const double *s0, const double *u_end, double t_end, double h,
                   double *s1, char *msg) {
    Work *w = m->work;
    int linear = (int)m->values[w->ihold] == 0; /* "linear" | "end" */
    (void)msg;
    if (w->ring) {
        for (int i = 0; i < wr_track_n; i++) w->P_start[i] = linear ? s0[1 + i] : u_end[i];
        wr_ring_advance(w->ring, s0 + 1 + wr_track_n, m->values[w->irr.iv], w->P_start, u_end, h,
                        s1 + 1 + wr_track_n);
    }
    if (wr_track_n_poles > 0) {
        int k = coefficients(w, h);
        /* x1 = E x0 + G0 P_start + G1 P_end in real arithmetic: the products C's complex ones
         * make (re re - im im as re re + (-im) im, the same bits; re im + im re; a complex
         * times a real, each part), in the same order, without their NaN branches */
        const double *Ea = w->Ea[k], *Eb = w->Eb[k], *G0 = w->G0[k], *G1 = w->G1[k];
        const double *x0 = s0 + 1 + wr_track_n;
        double *x1 = s1 + 1 + wr_track_n, *W = x1 + 2 * wr_track_n_poles;
        for (int i = 0; i < wr_track_n; i++) W[i] = 0.0;
        for (int r = 0; r < w->n_run; r++) { /* W_dst += each new mode's part, in the modes' order */
            int src = wr_track_src[w->run[r]], dst = wr_track_dst[w->run[r]];
            double P_end = u_end[src], P_start = linear ? s0[1 + src] : P_end;
            if (P_end != 0.0)
                W[dst] = run_step(w, w->run[r], w->run[r + 1], Ea, Eb, G0, G1, P_start, P_end, x0, x1, W[dst]);
            else /* G1 0 adds 0 (WheelRail.fmu's free track) */
                W[dst] = run_step(w, w->run[r], w->run[r + 1], Ea, Eb, G0, NULL, P_start, 0.0, x0, x1, W[dst]);
        }
    }
    s1[0] = t_end;
    for (int i = 0; i < wr_track_n; i++) s1[1 + i] = u_end[i];
    return WR_OK;
}

/* Outputs in table order: w0_1..w0_n, z_1..z_n, u_rail_1..u_rail_n. */
static void outputs(const WrModelArgs *m, const double *s, double *out) {
    const Work *w = m->work;
    int n = wr_track_n;
    double *w0 = out, *z = out + n, *u = out + 2 * n;
    for (int i = 0; i < n; i++) {
        double acc = 0.0;
        if (wr_track_n_poles == 0)
            for (int j = 0; j < n; j++) acc += wr_track_A[i * n + j] * s[1 + j];
        w0[i] = acc;
    }
    if (w->ring) wr_ring_deflections(w->ring, s + 1 + n, s + 1, w0);
    if (wr_track_n_poles > 0) memcpy(w0, s + 1 + n + 2 * wr_track_n_poles, sizeof(double) * (size_t)n); /* W */
    for (int i = 0; i < n; i++) {
        z[i] = wr_irregularity_z(m->values, &w->irr, i, s[0]);
        u[i] = w0[i] + z[i];
    }
}

void wr_track_step_response(const WrModelArgs *m, const double *s0, double h, double *A, double *R) {
    const Work *w = m->work;
    int n = wr_track_n, size = state_size();
    for (int j = 0; j < n; j++) { /* t slot 0, P = e_j */
        double *Rj = R + (size_t)j * (size_t)size;
        Rj[0] = 0.0;
        for (int i = 0; i < n; i++) Rj[1 + i] = i == j ? 1.0 : 0.0;
    }
    wr_ring_step_response(w->ring, s0 + 1 + n, m->values[w->irr.iv], h, A, R + 1 + n, (size_t)size);
}

const WrModel wr_track_model = {state_size, create, destroy, check, initial, advance, outputs};
