/*
 * Vehicle.fmu's wheel-rail contact, as vehicle_model/contact_laws.py and contact.py: each
 * law's force, static compression and implicit step solve (permanent, linear, Hertz with
 * loss of contact: Newton on the cubic a y^3 + y^2 - d = 0, y = sqrt(xi), from an upper
 * bound), and the n-wheel implicit solve: one linear solve when every law is affine, else
 * Newton on the wheels' residuals from their uncoupled forces, with a backtracking line search
 * and P >= 0 for a unilateral wheel.  Plus the small dense solve both use.
 */
#include <math.h>
#include <stdlib.h>

#include "wr_vehicle.h"

/* contact_laws.MAX_NEWTON, _STEP_RTOL, _NEAR; contact._MAX_NEWTON_N. */
#define MAX_NEWTON 60
#define STEP_RTOL 1e-16
#define NEAR 0.5
#define MAX_NEWTON_N 50
/* A function the compiler inlines wherever it is called (GCC and Clang; elsewhere, as it likes):
 * a body called with a constant n (two wheels: a bogie) then has its loops unrolled, the same
 * operations in the same order as the general one. */
#if defined(__GNUC__)
#define INLINE static inline __attribute__((always_inline))
#else
#define INLINE static inline
#endif
/* The n-wheel residual below which the forces solve the system, relative to the force scale. */
#define RESIDUAL_RTOL 1e-14
/* The smallest line-search factor (contact.ImplicitContacts.solve). */
#define MIN_LAMBDA 1e-6

double wr_contact_force(const WrContact *c, double xi) {
    if (c->law == HERTZ) return xi > 0.0 ? c->C_H * xi * sqrt(xi) : 0.0;
    return c->k_c * xi;
}

double wr_static_compression(const WrContact *c, double P) {
    if (c->law == HERTZ) return pow(P / c->C_H, 1.0 / 1.5);
    if (c->law == LINEAR) return P / c->k_c;
    return 0.0;
}

double wr_implicit_contact(const WrContact *c, double d, double s) {
    if (c->law == PERMANENT) return d / s;
    if (c->law == LINEAR) return c->k_c * d / (1.0 + c->k_c * s);
    if (!(d > 0.0)) return 0.0;
    double a = s * c->C_H, a3 = 3.0 * a;
    double y = sqrt(d);
    if (d * a * a >= NEAR) y = fmin(y, pow(d / a, 1.0 / 3.0));
    for (int it = 0; it < MAX_NEWTON; it++) {
        double f = (a * y + 1.0) * y * y - d;
        double step = f / (y * (a3 * y + 2.0));
        double y_new = y - step;
        if (y_new >= y || step <= STEP_RTOL * y) break;
        y = y_new;
    }
    return c->C_H * y * y * y;
}

/* wr_solve's body (INLINE: the Newton's two-wheel solve has n constant). */
INLINE int solve_n(double *A, double *B, int n, int m) {
    for (int k = 0; k < n; k++) {
        int p = k;
        for (int i = k + 1; i < n; i++)
            if (fabs(A[i * n + k]) > fabs(A[p * n + k])) p = i;
        if (A[p * n + k] == 0.0 || !isfinite(A[p * n + k])) return 0;
        if (p != k) {
            for (int j = 0; j < n; j++) {
                double t = A[k * n + j]; A[k * n + j] = A[p * n + j]; A[p * n + j] = t;
            }
            for (int j = 0; j < m; j++) {
                double t = B[k * m + j]; B[k * m + j] = B[p * m + j]; B[p * m + j] = t;
            }
        }
        for (int i = k + 1; i < n; i++) {
            double f = A[i * n + k] / A[k * n + k];
            if (f == 0.0) continue;
            for (int j = k; j < n; j++) A[i * n + j] -= f * A[k * n + j];
            for (int j = 0; j < m; j++) B[i * m + j] -= f * B[k * m + j];
        }
    }
    for (int k = n - 1; k >= 0; k--)
        for (int j = 0; j < m; j++) {
            double acc = B[k * m + j];
            for (int l = k + 1; l < n; l++) acc -= A[k * n + l] * B[l * m + j];
            B[k * m + j] = acc / A[k * n + k];
        }
    return 1;
}

/* Two wheels' Newton step (n = 2, one right-hand side) with n constant, anything else as given. */
int wr_solve(double *A, double *B, int n, int m) {
    return n == 2 && m == 1 ? solve_n(A, B, 2, 1) : solve_n(A, B, n, m);
}

size_t wr_contacts_scratch(int n) { return (size_t)(n * n + 6 * n + n * n); }

/* Wheel i's row (contact_laws.LawDefinition.residual): R, dR/dP, dR/dxi. */
INLINE void row(const WrContact *c, double P, double xi, double s_ii, double *R, double *dP, double *dxi) {
    if (c->law == PERMANENT) { /* xi = 0, divided by the wheel's compliance: a row in N */
        *R = xi / s_ii, *dP = 0.0, *dxi = 1.0 / s_ii;
    } else if (c->law == HERTZ && !(xi > 0.0)) {
        *R = P, *dP = 1.0, *dxi = 0.0;
    } else if (c->law == HERTZ) {
        double r = sqrt(xi); /* once for both */
        *R = P - c->C_H * xi * r, *dP = 1.0, *dxi = -(1.5 * c->C_H * r);
    } else {
        *R = P - c->k_c * xi, *dP = 1.0, *dxi = -c->k_c;
    }
}

/* fmax(a, b) for an a that is not NaN (a NaN b is passed over, as fmax does), inline: libm's
 * fmax is a call. */
static double larger(double a, double b) { return b > a ? b : a; }

/* R and dR/dP of every wheel at forces P; the max |R|. */
INLINE double residual(const WrContact *c, int n, const double *S, const double *d, const double *P, double *R,
                       double *J) {
    double norm = 0.0;
    for (int i = 0; i < n; i++) {
        const double *Si = S + i * n;
        double acc = 0.0, dP, dxi;
        for (int j = 0; j < n; j++) acc += Si[j] * P[j];
        row(c, P[i], d[i] - acc, Si[i], &R[i], &dP, &dxi);
        for (int j = 0; j < n; j++) J[i * n + j] = -dxi * Si[j];
        J[i * n + i] += dP;
        norm = larger(norm, fabs(R[i]));
    }
    return norm;
}

INLINE double max_abs(const double *x, int n) {
    double m = 0.0;
    for (int i = 0; i < n; i++) m = larger(m, fabs(x[i]));
    return m;
}

INLINE int contacts_n(const WrContact *c, int n, const double *S, const double *d, double *P, double *scratch) {
    double *J = scratch, *R = J + n * n, *step = R + n, *trial = step + n, *Rt = trial + n, *Jt = Rt + n;
    if (c->law != HERTZ) { /* every law affine, m_i P_i = k_i xi_i: (diag(m) + k S) P = k d */
        double m = c->law == PERMANENT ? 0.0 : 1.0, k = c->law == PERMANENT ? 1.0 : c->k_c;
        for (int i = 0; i < n; i++) {
            for (int j = 0; j < n; j++) J[i * n + j] = k * S[i * n + j];
            J[i * n + i] = m + J[i * n + i];
            P[i] = k * d[i];
        }
        return solve_n(J, P, n, 1);
    }
    double scale = 0.0;
    for (int i = 0; i < n; i++) {
        P[i] = wr_implicit_contact(c, d[i], S[i * n + i]);
        scale = larger(scale, fabs(d[i] / S[i * n + i])); /* the force that would close the largest gap */
    }
    /* R and J of the uncoupled forces (J unused when they solve it: S nearly diagonal) */
    double norm = residual(c, n, S, d, P, R, J);
    for (int it = 0; it < MAX_NEWTON_N; it++) {
        if (norm <= RESIDUAL_RTOL * larger(larger(scale, max_abs(P, n)), 1e-300)) break;
        for (int i = 0; i < n; i++) step[i] = R[i];
        if (!solve_n(J, step, n, 1)) return 0;
        double lam = 1.0, norm_trial, *swap;
        int same = 1;
        for (;;) {
            for (int i = 0; i < n; i++) { /* never < 0 off the rail (a NaN gives 0, as fmax) */
                double x = P[i] - lam * step[i];
                trial[i] = x > 0.0 ? x : 0.0;
            }
            norm_trial = residual(c, n, S, d, trial, Rt, Jt);
            if (norm_trial < norm || lam < MIN_LAMBDA) break;
            lam *= 0.5;
        }
        for (int i = 0; i < n; i++) same &= trial[i] == P[i]; /* as comparing bits: no P or trial is -0 */
        if (same) break;
        for (int i = 0; i < n; i++) P[i] = trial[i];
        swap = R, R = Rt, Rt = swap; /* the trial's R and J are now the current ones */
        swap = J, J = Jt, Jt = swap;
        norm = norm_trial;
    }
    return 1;
}

/* Two wheels (a bogie) with n constant (INLINE), any other number with n as given. */
int wr_implicit_contacts(const WrContact *c, int n, const double *S, const double *d, double *P, double *scratch) {
    return n == 2 ? contacts_n(c, 2, S, d, P, scratch) : contacts_n(c, n, S, d, P, scratch);
}
