/*
 * Vehicle.fmu's model, as vehicle_model/: a linear vehicle M x'' + C x' + K x = G - E P with
 * n_w wheels in contact (linear.LinearVehicle), either the chain of N masses (mass 1 = the
 * wheel; linear.chain_vehicle: M = diag m, K and C from the springs k[i] and dashpots c[i],
 * G = (m1+...+mN) g at the wheel or m_i g on each, from the tunable parameters) or a vehicle
 * file's M, K, C and loads G (wheelrail.model.vehicle_file, compiled in; G scaled by g / g of
 * the build when the loads come from gravity).  Integrated with Newmark's average-acceleration
 * rule with the contact forces implicit at the step end (newmark.NewmarkStepper), the contacts
 * solved as contact.py (wr_contact.c), the start at rest or in static equilibrium
 * (newmark.rest_state / static_state and their several-wheel forms).  The Newmark matrices
 * are refactored when h or a parameter they depend on changes.
 *
 * State: [x (n), v (n), a (n), u (n_w), P (n_w)].
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "wr_vehicle.h"

/* Generated (wr_data.c): the vehicle of the build. */
extern const int wr_vehicle_n;           /* degrees of freedom */
extern const int wr_vehicle_chain;       /* 1: the chain of the parameters m, k, c; 0: the matrices below */
extern const int wr_vehicle_n_wheels;
extern const int wr_vehicle_wheels[];    /* the wheels' DOFs (0-based), leading wheel first */
extern const double wr_vehicle_M[], wr_vehicle_K[], wr_vehicle_C[], wr_vehicle_G[]; /* a vehicle file's */
extern const double wr_vehicle_g;        /* the g of wr_vehicle_G (0: explicit loads) */
extern const int wr_vehicle_body;        /* the DOF WheelRail.fmu's F_ext loads (0-based) */

enum { G_WHEEL, G_EACH };            /* gravity choices */
/* Fixed-point iterations of the static compression (newmark.static_state; several wheels:
 * newmark._static_state_multi). */
#define MAX_STATIC 200
#define MAX_STATIC_MULTI 500

typedef struct {
    int n, nw;
    int im, ik, ic, iCH, ikc, icontact, igrav, iinit, ig;
    int valid, n_key;
    double h, *key, *now;          /* the parameters the factorisation was made for, and now */
    double *M, *K, *C, *G;         /* n x n, row-major; G n */
    double *T, *t0, *sv, *S;       /* X_pred = t0 + T X0; X1 = X_pred - sv P1 (sv 3n x nw); S nw x nw */
    double *fl;                    /* X_pred's change per N of F_ext on the body (3n) */
    double *A, *B, *d, *scratch;   /* scratch */
} Work;

static int state_size(void) { return 3 * wr_vehicle_n + 2 * wr_vehicle_n_wheels; }

static void destroy(void *work) {
    Work *w = work;
    if (!w) return;
    free(w->key); free(w->now); free(w->M); free(w->K); free(w->C); free(w->G); free(w->T); free(w->t0);
    free(w->fl); free(w->sv); free(w->S); free(w->A); free(w->B); free(w->d); free(w->scratch); free(w);
}

static void *create(const WrVar *vars, int n_vars, const char *resources, char *msg) {
    (void)resources; (void)msg;
    int n = wr_vehicle_n, nw = wr_vehicle_n_wheels, na = n + nw;
    size_t nn = (size_t)n * (size_t)n, big = (size_t)(3 * n) * (size_t)(3 * n);
    Work *w = calloc(1, sizeof *w);
    if (!w) return NULL;
    w->n = n;
    w->nw = nw;
    w->n_key = wr_vehicle_chain ? n + 2 * (n - 1) + 2 : 1;
    w->key = calloc((size_t)w->n_key, sizeof(double));
    w->now = calloc((size_t)w->n_key, sizeof(double));
    w->M = calloc(nn, sizeof(double));
    w->K = calloc(nn, sizeof(double));
    w->C = calloc(nn, sizeof(double));
    w->G = calloc((size_t)n, sizeof(double));
    w->T = calloc(big, sizeof(double));
    w->t0 = calloc((size_t)(3 * n), sizeof(double));
    w->sv = calloc((size_t)(3 * n * nw), sizeof(double));
    w->fl = calloc((size_t)(3 * n), sizeof(double));
    w->S = calloc((size_t)(nw * nw), sizeof(double));
    w->A = calloc((size_t)(na * na) + nn, sizeof(double));
    w->B = calloc((size_t)(na * na) + (size_t)(3 * n) * (size_t)(n + nw), sizeof(double));
    w->d = calloc((size_t)(2 * na), sizeof(double));
    w->scratch = calloc(wr_contacts_scratch(nw), sizeof(double));
    if (!w->key || !w->now || !w->M || !w->K || !w->C || !w->G || !w->T || !w->t0 || !w->sv || !w->fl || !w->S || !w->A
        || !w->B || !w->d || !w->scratch) {
        destroy(w);
        return NULL;
    }
    w->im = wr_index_in(vars, n_vars, "m[1]");
    w->ik = wr_index_in(vars, n_vars, "k[1]");
    w->ic = wr_index_in(vars, n_vars, "c[1]");
    w->iCH = wr_index_in(vars, n_vars, "C_H");
    w->ikc = wr_index_in(vars, n_vars, "k_c");
    w->icontact = wr_index_in(vars, n_vars, "contact");
    w->igrav = wr_index_in(vars, n_vars, "gravity");
    w->iinit = wr_index_in(vars, n_vars, "initial");
    w->ig = wr_index_in(vars, n_vars, "g");
    return w;
}

static double m_(const WrModelArgs *a, const Work *w, int i) { return a->values[w->im + i]; }
static double k_(const WrModelArgs *a, const Work *w, int i) { return a->values[w->ik + i]; }
static double c_(const WrModelArgs *a, const Work *w, int i) { return a->values[w->ic + i]; }

static int number(char *msg, const char *name, int index, double x, const char *unit, int allow_zero) {
    if (isfinite(x) && (x > 0.0 || (allow_zero && x == 0.0))) return 0;
    if (index > 0)
        snprintf(msg, WR_MSG, "`%s[%d]` must be finite and %s 0 %s, got %.17g", name, index,
                 allow_zero ? ">=" : ">", unit, x);
    else
        snprintf(msg, WR_MSG, "`%s` must be finite and %s 0 %s, got %.17g", name, allow_zero ? ">=" : ">", unit, x);
    return 1;
}

static int check(const WrModelArgs *a, char *msg) {
    const Work *w = a->work;
    if (wr_vehicle_chain) {
        for (int i = 0; i < w->n; i++)
            if (number(msg, "m", i + 1, m_(a, w, i), "kg", 0)) return WR_FAILED;
        for (int i = 0; i + 1 < w->n; i++) {
            if (number(msg, "k", i + 1, k_(a, w, i), "N/m", 0)) return WR_FAILED;
            if (number(msg, "c", i + 1, c_(a, w, i), "N.s/m", 1)) return WR_FAILED;
        }
    }
    if (w->ig >= 0 && number(msg, "g", 0, a->values[w->ig], "m/s^2", 0)) return WR_FAILED;
    if (number(msg, "C_H", 0, a->values[w->iCH], "N/m^1.5", 0)) return WR_FAILED;
    if (number(msg, "k_c", 0, a->values[w->ikc], "N/m", 0)) return WR_FAILED;
    return WR_OK;
}

static WrContact contact_of(const WrModelArgs *a, const Work *w) {
    WrContact c;
    c.law = (int)a->values[w->icontact];
    c.C_H = a->values[w->iCH];
    c.k_c = a->values[w->ikc];
    return c;
}

/* -- the vehicle's matrices (linear.chain_vehicle, or the file's) ------------------------ */
static void matrices(const WrModelArgs *a, Work *w) {
    int n = w->n;
    size_t nn = sizeof(double) * (size_t)(n * n);
    if (!wr_vehicle_chain) {
        double scale = w->ig >= 0 && wr_vehicle_g != 0.0 ? a->values[w->ig] / wr_vehicle_g : 1.0;
        memcpy(w->M, wr_vehicle_M, nn);
        memcpy(w->K, wr_vehicle_K, nn);
        memcpy(w->C, wr_vehicle_C, nn);
        for (int i = 0; i < n; i++) w->G[i] = wr_vehicle_G[i] * scale;
        return;
    }
    memset(w->M, 0, nn);
    memset(w->K, 0, nn);
    memset(w->C, 0, nn);
    for (int i = 0; i < n; i++) w->M[i * n + i] = m_(a, w, i);
    for (int i = 0; i + 1 < n; i++) {
        double kv = k_(a, w, i), cv = c_(a, w, i);
        w->K[i * n + i] += kv; w->K[(i + 1) * n + i + 1] += kv; w->K[i * n + i + 1] -= kv; w->K[(i + 1) * n + i] -= kv;
        w->C[i * n + i] += cv; w->C[(i + 1) * n + i + 1] += cv; w->C[i * n + i + 1] -= cv; w->C[(i + 1) * n + i] -= cv;
    }
    double g = a->values[w->ig];
    if ((int)a->values[w->igrav] == G_WHEEL) {
        double total = 0.0; /* ChainParams.P0 = (m1 + ... + mN) g */
        for (int i = 0; i < n; i++) total += m_(a, w, i);
        memset(w->G, 0, sizeof(double) * (size_t)n);
        w->G[0] = total * g;
    } else {
        for (int i = 0; i < n; i++) w->G[i] = m_(a, w, i) * g;
    }
}

/* The parameters the matrices depend on, into w->now; whether they equal w->key. */
static int same_key(const WrModelArgs *a, Work *w) {
    int j = 0, same = 1;
    if (wr_vehicle_chain) {
        for (int i = 0; i < w->n; i++) w->now[j++] = m_(a, w, i);
        for (int i = 0; i + 1 < w->n; i++) w->now[j++] = k_(a, w, i);
        for (int i = 0; i + 1 < w->n; i++) w->now[j++] = c_(a, w, i);
        w->now[j++] = a->values[w->ig];
        w->now[j++] = a->values[w->igrav];
    } else {
        w->now[j++] = w->ig >= 0 ? a->values[w->ig] : 0.0;
    }
    for (int i = 0; i < j; i++) same &= w->key[i] == w->now[i];
    return same;
}

/* Per-h matrices (newmark.NewmarkStepper._factor): [x1; v1; a1] = t0 + T X0 - sv P1, the
 * wheels' step compliance S = (k_inv E)[wheels]. */
static int factor(const WrModelArgs *a, Work *w, double h, char *msg) {
    int n = w->n, n3 = 3 * n, nw = w->nw;
    if (w->valid && w->h == h && same_key(a, w)) return WR_OK;
    same_key(a, w);
    memcpy(w->key, w->now, sizeof(double) * (size_t)w->n_key);
    matrices(a, w);
    double *keff = w->A, *kinv = w->B, *S = w->B + n * n; /* S: n x 3n */
    double c4 = 4.0 / (h * h), c2 = 2.0 / h, c4h = 4.0 / h;
    for (int i = 0; i < n * n; i++) keff[i] = w->K[i] + c2 * w->C[i] + c4 * w->M[i];
    for (int i = 0; i < n * n; i++) kinv[i] = i % (n + 1) == 0 ? 1.0 : 0.0;
    if (!wr_solve(keff, kinv, n, n)) {
        snprintf(msg, WR_MSG, "the Newmark matrix K + 2/h C + 4/h^2 M is singular for h = %.17g s", h);
        w->valid = 0;
        return WR_FAILED;
    }
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n3; j++) {
            double acc = 0.0;
            for (int l = 0; l < n; l++) {
                double b;
                if (j < n) b = c4 * w->M[l * n + j] + c2 * w->C[l * n + j];
                else if (j < 2 * n) b = c4h * w->M[l * n + j - n] + w->C[l * n + j - n];
                else b = w->M[l * n + j - 2 * n];
                acc += kinv[i * n + l] * b;
            }
            S[i * n3 + j] = acc;
        }
    for (int i = 0; i < n; i++) {
        double g0 = 0.0;
        for (int l = 0; l < n; l++) g0 += kinv[i * n + l] * w->G[l];
        w->t0[i] = g0;
        w->t0[n + i] = 0.5 * h * c4 * g0;
        w->t0[2 * n + i] = c4 * g0;
        double f = kinv[i * n + wr_vehicle_body]; /* newmark.NewmarkStepper._load: k_inv e_body */
        w->fl[i] = f;
        w->fl[n + i] = c2 * f;
        w->fl[2 * n + i] = c4 * f;
        for (int k = 0; k < nw; k++) {
            double s_vec = kinv[i * n + wr_vehicle_wheels[k]]; /* k_inv E */
            w->sv[i * nw + k] = s_vec;
            w->sv[(n + i) * nw + k] = c2 * s_vec;
            w->sv[(2 * n + i) * nw + k] = c4 * s_vec;
        }
    }
    for (int k = 0; k < nw; k++)
        for (int l = 0; l < nw; l++) w->S[k * nw + l] = kinv[wr_vehicle_wheels[k] * n + wr_vehicle_wheels[l]];
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n3; j++) {
            /* A_x = 4/h^2 (S - [I, h I, 0]) - [0, 0, I];  V_x = [0, I, h/2 I] + h/2 A_x */
            double sub = (j == i) ? 1.0 : (j == n + i) ? h : 0.0;
            double ax = c4 * (S[i * n3 + j] - sub) - (j == 2 * n + i ? 1.0 : 0.0);
            double vx = ((j == n + i) ? 1.0 : (j == 2 * n + i) ? 0.5 * h : 0.0) + 0.5 * h * ax;
            w->T[i * n3 + j] = S[i * n3 + j];
            w->T[(n + i) * n3 + j] = vx;
            w->T[(2 * n + i) * n3 + j] = ax;
        }
    w->h = h;
    w->valid = 1;
    return WR_OK;
}

/* -- the start --------------------------------------------------------------------------- */
/* At rest (newmark.rest_state): x = 0 but a permanent wheel on its rail, v = 0,
 * a = M^-1 (G - K x - E P). */
static int rest(Work *w, const double *u0, double *s, const WrContact *c, char *msg) {
    int n = w->n, nw = w->nw;
    double *P = s + 3 * n + nw, *Mc = w->A, *rhs = w->d;
    memset(s, 0, sizeof(double) * (size_t)state_size());
    for (int k = 0; k < nw; k++) {
        if (c->law == PERMANENT) s[wr_vehicle_wheels[k]] = u0[k];
        else P[k] = wr_contact_force(c, -u0[k]);
        s[3 * n + k] = u0[k];
    }
    for (int i = 0; i < n; i++) {
        double kx = 0.0;
        for (int l = 0; l < n; l++) kx += w->K[i * n + l] * s[l];
        rhs[i] = w->G[i] - kx;
    }
    for (int k = 0; k < nw; k++) rhs[wr_vehicle_wheels[k]] -= P[k];
    memcpy(Mc, w->M, sizeof(double) * (size_t)(n * n));
    if (!wr_solve(Mc, rhs, n, 1)) {
        snprintf(msg, WR_MSG, "the vehicle's mass matrix `M` is singular");
        return WR_FAILED;
    }
    memcpy(s + 2 * n, rhs, sizeof(double) * (size_t)n);
    return WR_OK;
}

/* Static equilibrium (newmark.static_state, _static_state_multi): [K E; E^T 0] [x; P] = [G; x_w],
 * P affine in the compressions xi (x_w = u0 + xi); each wheel's law fixes its xi. */
static int equilibrium(Work *w, const double *u0, double *s, const WrContact *c, char *msg) {
    int n = w->n, nw = w->nw, na = n + nw;
    double *A = w->A, *inv = w->B, *sol0 = w->d, *xi = w->d + na, *xi_new = w->scratch;
    memset(A, 0, sizeof(double) * (size_t)(na * na));
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) A[i * na + j] = w->K[i * n + j];
    for (int k = 0; k < nw; k++) A[wr_vehicle_wheels[k] * na + n + k] = A[(n + k) * na + wr_vehicle_wheels[k]] = 1.0;
    for (int i = 0; i < na * na; i++) inv[i] = i % (na + 1) == 0 ? 1.0 : 0.0;
    if (!wr_solve(A, inv, na, na)) {
        snprintf(msg, WR_MSG, "vehicle has no static equilibrium on %s: `K` with the wheel%s fixed is singular",
                 nw > 1 ? "its wheels" : "the wheel", nw > 1 ? "s" : "");
        return WR_FAILED;
    }
    for (int i = 0; i < na; i++) {
        double acc = 0.0;
        for (int j = 0; j < n; j++) acc += inv[i * na + j] * w->G[j];
        for (int k = 0; k < nw; k++) acc += inv[i * na + n + k] * u0[k];
        sol0[i] = acc;
    }
    for (int k = 0; k < nw; k++) {
        if (!(sol0[n + k] > 0.0)) {
            snprintf(msg, WR_MSG, "vehicle has no static contact: the static load of wheel %d, %g N, is not > 0 N",
                     k + 1, sol0[n + k]);
            return WR_FAILED;
        }
        xi[k] = 0.0;
    }
    if (c->law != PERMANENT)
        for (int it = 0; it < (nw > 1 ? MAX_STATIC_MULTI : MAX_STATIC); it++) {
            int done = 1;
            for (int k = 0; k < nw; k++) {
                double P = sol0[n + k];
                for (int l = 0; l < nw; l++) P += inv[(n + k) * na + n + l] * xi[l];
                xi_new[k] = wr_static_compression(c, fmax(P, 0.0));
                done &= fabs(xi_new[k] - xi[k]) <= 1e-15 * fmax(fabs(xi_new[k]), 1e-300);
            }
            memcpy(xi, xi_new, sizeof(double) * (size_t)nw);
            if (done) break;
        }
    memset(s, 0, sizeof(double) * (size_t)state_size());
    for (int i = 0; i < na; i++) {
        double x = sol0[i];
        for (int l = 0; l < nw; l++) x += inv[i * na + n + l] * xi[l];
        if (i < n) s[i] = x;
        else s[3 * n + nw + (i - n)] = x;
    }
    for (int k = 0; k < nw; k++) s[3 * n + k] = u0[k];
    return WR_OK;
}

int wr_vehicle_start(const WrModelArgs *a, const double *u0, double F0, double *s, char *msg) {
    Work *w = a->work;
    WrContact c = contact_of(a, w);
    int code;
    matrices(a, w); /* the same matrices as the factorisation's when its key is current */
    if (F0 != 0.0) w->G[wr_vehicle_body] += F0; /* vehicle.VehicleModel.initial: under G + e_j F(t0) */
    code = (int)a->values[w->iinit] == 1 ? equilibrium(w, u0, s, &c, msg) : rest(w, u0, s, &c, msg);
    if (F0 != 0.0) matrices(a, w);
    return code;
}

static int initial(const WrModelArgs *a, const double *u, double *s, char *msg) {
    return wr_vehicle_start(a, u, 0.0, s, msg);
}

int wr_vehicle_predict(const WrModelArgs *a, const double *s0, double h, double F_end, double *s1,
                       const double **S, char *msg) {
    Work *w = a->work;
    int n3 = 3 * w->n;
    if (factor(a, w, h, msg) != WR_OK) return WR_FAILED;
    int i = 0;
    for (; i + 1 < n3; i += 2) { /* two rows at once: two independent sums, each in j's order */
        const double *T0 = w->T + (size_t)i * (size_t)n3, *T1 = T0 + n3;
        double acc0 = 0.0, acc1 = 0.0;
        for (int j = 0; j < n3; j++) {
            acc0 += T0[j] * s0[j];
            acc1 += T1[j] * s0[j];
        }
        s1[i] = w->t0[i] + acc0;
        s1[i + 1] = w->t0[i + 1] + acc1;
    }
    for (; i < n3; i++) {
        double acc = 0.0;
        for (int j = 0; j < n3; j++) acc += w->T[i * n3 + j] * s0[j];
        s1[i] = w->t0[i] + acc;
    }
    if (F_end != 0.0) /* as newmark.NewmarkStepper.advance: without a load, every bit as before */
        for (int i = 0; i < n3; i++) s1[i] = s1[i] + w->fl[i] * F_end;
    *S = w->S;
    return WR_OK;
}

void wr_vehicle_correct(const WrModelArgs *a, double *s1, const double *u_end, const double *P) {
    const Work *w = a->work;
    int n3 = 3 * w->n, nw = w->nw;
    for (int i = 0; i < n3; i++) { /* two wheels a pass (a bogie's in one), the same sum */
        const double *sv = w->sv + (size_t)i * (size_t)nw;
        double acc = 0.0;
        int k = 0;
        for (; k + 1 < nw; k += 2) acc = acc + sv[k] * P[k] + sv[k + 1] * P[k + 1];
        if (k < nw) acc += sv[k] * P[k];
        s1[i] -= acc;
    }
    for (int k = 0; k < nw; k++) s1[n3 + k] = u_end[k], s1[n3 + nw + k] = P[k];
}

WrContact wr_vehicle_contact(const WrModelArgs *a) { return contact_of(a, a->work); }

static int advance(const WrModelArgs *a, const double *s0, const double *u_end, double t_end, double h, double *s1,
                   char *msg) {
    Work *w = a->work;
    int nw = w->nw;
    WrContact c = contact_of(a, w);
    double *P = w->d + nw, *gap = w->d;
    const double *S;
    (void)t_end;
    if (wr_vehicle_predict(a, s0, h, 0.0, s1, &S, msg) != WR_OK) return WR_FAILED;
    for (int k = 0; k < nw; k++) gap[k] = s1[wr_vehicle_wheels[k]] - u_end[k];
    if (nw == 1) {
        P[0] = wr_implicit_contact(&c, gap[0], S[0]);
    } else if (!wr_implicit_contacts(&c, nw, S, gap, P, w->scratch)) { /* not finite: the step is refused */
        snprintf(msg, WR_MSG, "the wheels' contact system has no finite solution for h = %.17g s", h);
        return WR_REFUSED;
    }
    wr_vehicle_correct(a, s1, u_end, P);
    return WR_OK;
}

/* Outputs in table order: P_1..P_nw, w_1..w_n. */
static void outputs(const WrModelArgs *a, const double *s, double *out) {
    const Work *w = a->work;
    for (int k = 0; k < w->nw; k++) out[k] = s[3 * w->n + w->nw + k];
    for (int i = 0; i < w->n; i++) out[w->nw + i] = s[i];
}

const WrModel wr_vehicle_model = {state_size, create, destroy, check, initial, advance, outputs};
