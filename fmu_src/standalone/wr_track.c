/*
 * Track.fmu's model (one contact), as track_model/track.py: the rail deflection w0 under
 * the moving wheel, quasi-static (Eq. 5, w0 = alpha(0; v) P) or dynamic (the pole-residue
 * realisation of track_model/realisation.py, DynamicResponse: modes x_j' = p_j x_j + P,
 * advanced exactly for P linear over a step, w0 = sum_j m_j Re(r_j x_j)); the corrugation of
 * Eq. 18 (track_model/irregularity.py, Corrugation) under the wheel at x = v t; outputs w0, z,
 * u_rail = w0 + z.  The fit (poles, residues) is computed by the Python builder and compiled
 * in (wr_data.c); what would change it (v, the track parameters) is fixed at build time.
 *
 * State: [t, P, Re x_1, Im x_1, ..., Re x_n, Im x_n].
 */
#include <complex.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "wr_fmu.h"

/* Generated (wr_data.c): the rail response of the build. */
extern const int wr_track_n_poles;           /* 0: quasi-static */
extern const double wr_track_alpha0;         /* alpha(0; v) [m/N] */
extern const double wr_track_poles[];        /* re, im pairs [rad/s] */
extern const double wr_track_residues[];     /* re, im pairs [m/(N s)] */
extern const double wr_track_mult[];         /* 2 for a conjugate pair, 1 for a real pole */

#define WR_PI 3.14159265358979323846
/* Steps whose coefficients are kept (steps are usually constant). */
#define N_CACHED 4
/* |z| below which phi1, phi2 come from their Taylor series (as realisation._phi12). */
#define PHI_SMALL 0.5
#define PHI_TERMS 20

typedef struct {
    int n;
    double h[N_CACHED];
    double complex *E[N_CACHED], *G0[N_CACHED], *G1[N_CACHED];
    int next;
    int iv, ie, ix1, ix2, iwl, iinit, ihold;
} Work;

static int state_size(void) { return 2 + 2 * wr_track_n_poles; }

static void *create(void) {
    Work *w = calloc(1, sizeof *w);
    size_t n = (size_t)(wr_track_n_poles > 0 ? wr_track_n_poles : 1);
    if (!w) return NULL;
    for (int k = 0; k < N_CACHED; k++) {
        w->E[k] = calloc(n, sizeof(double complex));
        w->G0[k] = calloc(n, sizeof(double complex));
        w->G1[k] = calloc(n, sizeof(double complex));
        if (!w->E[k] || !w->G0[k] || !w->G1[k]) {
            for (int j = 0; j <= k; j++) free(w->E[j]), free(w->G0[j]), free(w->G1[j]);
            free(w);
            return NULL;
        }
    }
    w->iv = wr_index("v");
    w->ie = wr_index("e");
    w->ix1 = wr_index("x_z1");
    w->ix2 = wr_index("x_z2");
    w->iwl = wr_index("wavelength");
    w->iinit = wr_index("initial");
    w->ihold = wr_index("hold");
    return w;
}

static void destroy(void *work) {
    Work *w = work;
    if (!w) return;
    for (int k = 0; k < N_CACHED; k++) free(w->E[k]), free(w->G0[k]), free(w->G1[k]);
    free(w);
}

static int check(const WrModelArgs *m, char *msg) {
    const Work *w = m->work;
    double e = m->values[w->ie], x1 = m->values[w->ix1], x2 = m->values[w->ix2], wl = m->values[w->iwl];
    if (!(isfinite(e) && e >= 0.0)) {
        snprintf(msg, WR_MSG, "`e` must be finite and >= 0 m, got %.17g", e);
        return WR_FAILED;
    }
    if (!(isfinite(wl) && wl > 0.0)) {
        snprintf(msg, WR_MSG, "`wavelength` must be finite and > 0 m, got %.17g", wl);
        return WR_FAILED;
    }
    if (!isfinite(x1)) {
        snprintf(msg, WR_MSG, "`x_z1` must be a finite position in m, got %.17g", x1);
        return WR_FAILED;
    }
    if (!isfinite(x2)) {
        snprintf(msg, WR_MSG, "`x_z2` must be a finite position in m, got %.17g", x2);
        return WR_FAILED;
    }
    if (x2 < x1) {
        snprintf(msg, WR_MSG, "`x_z2` must be >= x_z1 = %.17g m, got %.17g", x1, x2);
        return WR_FAILED;
    }
    return WR_OK;
}

/* re + i im (C99 has no CMPLX; a complex is laid out as an array of two). */
static double complex cmplx(double re, double im) {
    double complex z;
    ((double *)&z)[0] = re;
    ((double *)&z)[1] = im;
    return z;
}

static double complex pole(int j) { return cmplx(wr_track_poles[2 * j], wr_track_poles[2 * j + 1]); }

static int initial(const WrModelArgs *m, const double *u, double *s, char *msg) {
    const Work *w = m->work;
    int preload = (int)m->values[w->iinit] == 1; /* "static": the steady state under P */
    (void)msg;
    s[0] = 0.0;
    s[1] = u[0];
    for (int j = 0; j < wr_track_n_poles; j++) {
        double complex x = preload ? -u[0] / pole(j) : 0.0;
        s[2 + 2 * j] = creal(x);
        s[3 + 2 * j] = cimag(x);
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

/* The cache slot of step h, computing (E, G0, G1) with x(t+h) = E x + G0 P_start + G1 P_end. */
static int coefficients(Work *w, double h) {
    for (int k = 0; k < w->n; k++)
        if (w->h[k] == h) return k;
    int k = w->n < N_CACHED ? w->n++ : (w->next++ % N_CACHED);
    w->h[k] = h;
    for (int j = 0; j < wr_track_n_poles; j++) {
        double complex z = pole(j) * h, p1, p2;
        phi12(z, &p1, &p2);
        w->E[k][j] = cexp(z);
        w->G0[k][j] = h * (p1 - p2);
        w->G1[k][j] = h * p2;
    }
    return k;
}

static int advance(const WrModelArgs *m, const double *s0, const double *u_end, double t_end, double h,
                   double *s1, char *msg) {
    Work *w = m->work;
    double P_end = u_end[0];
    double P_start = (int)m->values[w->ihold] == 0 ? s0[1] : P_end; /* "linear" | "end" */
    (void)msg;
    if (wr_track_n_poles > 0) {
        int k = coefficients(w, h);
        for (int j = 0; j < wr_track_n_poles; j++) {
            double complex x = cmplx(s0[2 + 2 * j], s0[3 + 2 * j]);
            x = w->E[k][j] * x + w->G0[k][j] * P_start + w->G1[k][j] * P_end;
            s1[2 + 2 * j] = creal(x);
            s1[3 + 2 * j] = cimag(x);
        }
    }
    s1[0] = t_end;
    s1[1] = P_end;
    return WR_OK;
}

/* Eq. 18: z = -(e/2) (1 - cos(2 pi x / wavelength)) on [x_z1, x_z2], else 0. */
static double corrugation(const WrModelArgs *m, const Work *w, double x) {
    double e = m->values[w->ie];
    if (x < m->values[w->ix1] || x > m->values[w->ix2] || e == 0.0) return 0.0;
    return -0.5 * e * (1.0 - cos(2.0 * WR_PI * x / m->values[w->iwl]));
}

static void outputs(const WrModelArgs *m, const double *s, double *out) {
    const Work *w = m->work;
    double w0 = 0.0;
    if (wr_track_n_poles == 0) {
        w0 = wr_track_alpha0 * s[1];
    } else {
        for (int j = 0; j < wr_track_n_poles; j++) {
            double re = wr_track_residues[2 * j] * s[2 + 2 * j] - wr_track_residues[2 * j + 1] * s[3 + 2 * j];
            w0 += wr_track_mult[j] * re;
        }
    }
    double z = corrugation(m, w, m->values[w->iv] * s[0]);
    out[0] = w0;
    out[1] = z;
    out[2] = w0 + z;
}

const WrModel wr_model = {state_size, create, destroy, check, initial, advance, outputs};
