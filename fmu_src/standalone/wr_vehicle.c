/*
 * Vehicle.fmu's model (one contact), as vehicle_model/: the chain of N masses (mass 1 = the
 * wheel; linear.chain_vehicle: M = diag m, K and C from the springs k[i] and dashpots c[i]
 * between masses i and i+1, G = (m1+...+mN) g at the wheel or m_i g on each), integrated with
 * Newmark's average-acceleration rule with the contact force implicit at the step end
 * (newmark.NewmarkStepper), the contact solved as contact.solve_implicit_contact (permanent,
 * linear, Hertz with loss of contact); the start at rest or in static equilibrium
 * (newmark.rest_state / static_state).  The Newmark matrices are refactored when h or m, k,
 * c change (all tunable).
 *
 * State: [x (N), v (N), a (N), u, P].
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "wr_fmu.h"

/* Generated (wr_data.c): the number of masses of the build. */
extern const int wr_vehicle_n;

enum { PERMANENT, LINEAR, HERTZ };   /* contact choices, in table order */
enum { G_WHEEL, G_EACH };            /* gravity choices */
/* Newton iterations on the Hertz cubic (contact._MAX_NEWTON); fixed-point iterations of the
 * static compression (newmark.static_state). */
#define MAX_NEWTON 60
#define MAX_STATIC 200

typedef struct {
    int n;
    int im, ik, ic, iCH, ikc, icontact, igrav, iinit, ig;
    /* the factorisation of (h, m, k, c, g, gravity) */
    int valid;
    double h, *key;              /* key: m, k, c, g, gravity as used */
    double *M, *K, *C, *G;       /* n x n, row-major; G n */
    double *T, *t0, *sv, s;      /* X_pred = t0 + T X; X1 = X_pred - sv P1 */
    double *tmp;                 /* scratch: n x n (n + 1) x (n + 1) and more */
} Work;

static int n_key(int n) { return n + 2 * (n - 1) + 2; }

static int state_size(void) { return 3 * wr_vehicle_n + 2; }

static void *create(void) {
    int n = wr_vehicle_n;
    size_t nn = (size_t)n * (size_t)n, big = (size_t)(3 * n) * (size_t)(3 * n);
    Work *w = calloc(1, sizeof *w);
    if (!w) return NULL;
    w->n = n;
    w->key = calloc((size_t)n_key(n), sizeof(double));
    w->M = calloc(nn, sizeof(double));
    w->K = calloc(nn, sizeof(double));
    w->C = calloc(nn, sizeof(double));
    w->G = calloc((size_t)n, sizeof(double));
    w->T = calloc(big, sizeof(double));
    w->t0 = calloc((size_t)(3 * n), sizeof(double));
    w->sv = calloc((size_t)(3 * n), sizeof(double));
    w->tmp = calloc(6 * (size_t)(n + 1) * (size_t)(n + 1) + 4 * nn + (size_t)(8 * n), sizeof(double));
    if (!w->key || !w->M || !w->K || !w->C || !w->G || !w->T || !w->t0 || !w->sv || !w->tmp) {
        free(w->key); free(w->M); free(w->K); free(w->C); free(w->G); free(w->T); free(w->t0); free(w->sv);
        free(w->tmp); free(w);
        return NULL;
    }
    w->im = wr_index("m[1]");
    w->ik = n > 1 ? wr_index("k[1]") : -1;
    w->ic = n > 1 ? wr_index("c[1]") : -1;
    w->iCH = wr_index("C_H");
    w->ikc = wr_index("k_c");
    w->icontact = wr_index("contact");
    w->igrav = wr_index("gravity");
    w->iinit = wr_index("initial");
    w->ig = wr_index("g");
    return w;
}

static void destroy(void *work) {
    Work *w = work;
    if (!w) return;
    free(w->key); free(w->M); free(w->K); free(w->C); free(w->G); free(w->T); free(w->t0); free(w->sv);
    free(w->tmp); free(w);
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
    for (int i = 0; i < w->n; i++)
        if (number(msg, "m", i + 1, m_(a, w, i), "kg", 0)) return WR_FAILED;
    for (int i = 0; i + 1 < w->n; i++) {
        if (number(msg, "k", i + 1, k_(a, w, i), "N/m", 0)) return WR_FAILED;
        if (number(msg, "c", i + 1, c_(a, w, i), "N.s/m", 1)) return WR_FAILED;
    }
    if (number(msg, "g", 0, a->values[w->ig], "m/s^2", 0)) return WR_FAILED;
    if (number(msg, "C_H", 0, a->values[w->iCH], "N/m^1.5", 0)) return WR_FAILED;
    if (number(msg, "k_c", 0, a->values[w->ikc], "N/m", 0)) return WR_FAILED;
    return WR_OK;
}

/* -- the chain's matrices (linear.chain_vehicle) ---------------------------------------- */
static void chain(const WrModelArgs *a, Work *w) {
    int n = w->n;
    memset(w->M, 0, sizeof(double) * (size_t)(n * n));
    memset(w->K, 0, sizeof(double) * (size_t)(n * n));
    memset(w->C, 0, sizeof(double) * (size_t)(n * n));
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

/* inv <- A^-1 (n x n) by Gauss-Jordan elimination with partial pivoting; 0 if singular.
 * A is overwritten. */
static int invert(double *A, double *inv, int n) {
    for (int i = 0; i < n * n; i++) inv[i] = 0.0;
    for (int i = 0; i < n; i++) inv[i * n + i] = 1.0;
    for (int k = 0; k < n; k++) {
        int p = k;
        for (int i = k + 1; i < n; i++)
            if (fabs(A[i * n + k]) > fabs(A[p * n + k])) p = i;
        if (A[p * n + k] == 0.0) return 0;
        if (p != k)
            for (int j = 0; j < n; j++) {
                double t = A[k * n + j]; A[k * n + j] = A[p * n + j]; A[p * n + j] = t;
                t = inv[k * n + j]; inv[k * n + j] = inv[p * n + j]; inv[p * n + j] = t;
            }
        double pivot = A[k * n + k];
        for (int j = 0; j < n; j++) A[k * n + j] /= pivot, inv[k * n + j] /= pivot;
        for (int i = 0; i < n; i++) {
            double f = A[i * n + k];
            if (i == k || f == 0.0) continue;
            for (int j = 0; j < n; j++) A[i * n + j] -= f * A[k * n + j], inv[i * n + j] -= f * inv[k * n + j];
        }
    }
    return 1;
}

/* Whether the factorisation was made for the current m, k, c, g and gravity; with `store`,
 * record them as its key. */
static int same_key(const WrModelArgs *a, Work *w, int store) {
    int n = w->n, j = 0, same = 1;
    double now[4 * 128];
    double *key = n_key(n) <= 4 * 128 ? now : NULL;
    if (!key) return 0; /* a chain that long: refactor every time */
    for (int i = 0; i < n; i++) key[j++] = m_(a, w, i);
    for (int i = 0; i + 1 < n; i++) key[j++] = k_(a, w, i);
    for (int i = 0; i + 1 < n; i++) key[j++] = c_(a, w, i);
    key[j++] = a->values[w->ig];
    key[j++] = a->values[w->igrav];
    for (int i = 0; i < j; i++) same &= w->key[i] == key[i];
    if (store) memcpy(w->key, key, sizeof(double) * (size_t)j);
    return same;
}

/* Per-h matrices (newmark.NewmarkStepper._factor): [x1; v1; a1] = t0 + T X0 - sv P1. */
static int factor(const WrModelArgs *a, Work *w, double h, char *msg) {
    int n = w->n, n3 = 3 * n;
    if (w->valid && w->h == h && same_key(a, w, 0)) return WR_OK;
    same_key(a, w, 1);
    chain(a, w);
    double *keff = w->tmp, *kinv = keff + n * n, *S = kinv + n * n; /* S: n x 3n */
    double c4 = 4.0 / (h * h), c2 = 2.0 / h, c4h = 4.0 / h;
    for (int i = 0; i < n * n; i++) keff[i] = w->K[i] + c2 * w->C[i] + c4 * w->M[i];
    if (!invert(keff, kinv, n)) {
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
        double s_vec = kinv[i * n + 0]; /* k_inv e_w, wheel = DOF 0 */
        w->sv[i] = s_vec;
        w->sv[n + i] = c2 * s_vec;
        w->sv[2 * n + i] = c4 * s_vec;
    }
    w->s = kinv[0];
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

/* -- contact (contact.py) ------------------------------------------------------------ */
static double contact_force(int law, double C_H, double k_c, double xi) {
    if (law == HERTZ) return xi > 0.0 ? C_H * xi * sqrt(xi) : 0.0;
    return k_c * xi;
}

static double static_compression(int law, double C_H, double k_c, double P) {
    if (law == HERTZ) return pow(P / C_H, 2.0 / 3.0);
    if (law == LINEAR) return P / k_c;
    return 0.0;
}

/* P = law(d - s P) (contact.solve_implicit_contact). */
static double implicit_contact(int law, double C_H, double k_c, double d, double s) {
    if (law == PERMANENT) return d / s;
    if (law == LINEAR) return k_c * d / (1.0 + k_c * s);
    if (d <= 0.0) return 0.0;
    double a = s * C_H;
    double y = fmin(sqrt(d), pow(d / a, 1.0 / 3.0));
    for (int it = 0; it < MAX_NEWTON; it++) {
        double f = (a * y + 1.0) * y * y - d;
        double step = f / (y * (3.0 * a * y + 2.0));
        double y_new = y - step;
        if (y_new >= y || step <= 1e-16 * y) break;
        y = y_new;
    }
    return C_H * y * y * y;
}

/* -- the model --------------------------------------------------------------------------- */
static int rest(const WrModelArgs *a, Work *w, double u0, double *s, int law, double C_H, double k_c) {
    int n = w->n;
    double P;
    memset(s, 0, sizeof(double) * (size_t)state_size());
    if (law == PERMANENT) {
        s[0] = u0;
        P = 0.0;
    } else {
        P = contact_force(law, C_H, k_c, -u0);
    }
    for (int i = 0; i < n; i++) { /* a = M^-1 (G - K x - C v - e_w P), M diagonal */
        double kx = 0.0;
        for (int l = 0; l < n; l++) kx += w->K[i * n + l] * s[l];
        double rhs = w->G[i] - kx - 0.0 - (i == 0 ? P : 0.0);
        s[2 * n + i] = rhs / m_(a, w, i);
    }
    s[3 * n] = u0;
    s[3 * n + 1] = P;
    return WR_OK;
}

/* Static equilibrium (newmark.static_state): [K e_w; e_w^T 0] [x; P] = [G; x_w]. */
static int equilibrium(Work *w, double u0, double *s, int law, double C_H, double k_c, char *msg) {
    int n = w->n, n1 = n + 1;
    double *A = w->tmp, *inv = A + n1 * n1, *sol0 = inv + n1 * n1;
    memset(A, 0, sizeof(double) * (size_t)(n1 * n1));
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) A[i * n1 + j] = w->K[i * n + j];
    A[0 * n1 + n] = 1.0;
    A[n * n1 + 0] = 1.0;
    if (!invert(A, inv, n1)) {
        snprintf(msg, WR_MSG, "vehicle has no static equilibrium on the wheel: `K` with the wheel fixed is singular");
        return WR_FAILED;
    }
    for (int i = 0; i < n1; i++) {
        double acc = 0.0;
        for (int j = 0; j < n; j++) acc += inv[i * n1 + j] * w->G[j];
        sol0[i] = acc + inv[i * n1 + n] * u0;
    }
    double P_a = sol0[n], P_b = inv[n * n1 + n], xi = 0.0;
    if (!(P_a > 0.0)) {
        snprintf(msg, WR_MSG, "vehicle has no static contact: the static wheel load %g N is not > 0 N", P_a);
        return WR_FAILED;
    }
    if (law != PERMANENT)
        for (int it = 0; it < MAX_STATIC; it++) {
            double xi_new = static_compression(law, C_H, k_c, fmax(P_a + P_b * xi, 0.0));
            if (fabs(xi_new - xi) <= 1e-15 * fmax(xi_new, 1e-300)) {
                xi = xi_new;
                break;
            }
            xi = xi_new;
        }
    memset(s, 0, sizeof(double) * (size_t)state_size());
    for (int i = 0; i < n; i++) s[i] = sol0[i] + inv[i * n1 + n] * xi;
    s[3 * n] = u0;
    s[3 * n + 1] = sol0[n] + inv[n * n1 + n] * xi;
    return WR_OK;
}

static int initial(const WrModelArgs *a, const double *u, double *s, char *msg) {
    Work *w = a->work;
    int law = (int)a->values[w->icontact];
    double C_H = a->values[w->iCH], k_c = a->values[w->ikc];
    chain(a, w); /* the same matrices as the factorisation's when its key is current */
    if ((int)a->values[w->iinit] == 1) return equilibrium(w, u[0], s, law, C_H, k_c, msg);
    return rest(a, w, u[0], s, law, C_H, k_c);
}

static int advance(const WrModelArgs *a, const double *s0, const double *u_end, double t_end, double h, double *s1,
                   char *msg) {
    Work *w = a->work;
    int n3 = 3 * w->n, law = (int)a->values[w->icontact];
    (void)t_end;
    if (factor(a, w, h, msg) != WR_OK) return WR_FAILED;
    for (int i = 0; i < n3; i++) {
        double acc = 0.0;
        for (int j = 0; j < n3; j++) acc += w->T[i * n3 + j] * s0[j];
        s1[i] = w->t0[i] + acc;
    }
    double P1 = implicit_contact(law, a->values[w->iCH], a->values[w->ikc], s1[0] - u_end[0], w->s);
    for (int i = 0; i < n3; i++) s1[i] -= w->sv[i] * P1;
    s1[n3] = u_end[0];
    s1[n3 + 1] = P1;
    return WR_OK;
}

static void outputs(const WrModelArgs *a, const double *s, double *out) {
    const Work *w = a->work;
    out[0] = s[3 * w->n + 1];
    for (int i = 0; i < w->n; i++) out[1 + i] = s[i];
}

const WrModel wr_model = {state_size, create, destroy, check, initial, advance, outputs};
