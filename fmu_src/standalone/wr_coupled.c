/*
 * WheelRail.fmu's model: the standalone Track.fmu's and Vehicle.fmu's models (wr_track.c,
 * wr_vehicle.c, their code as it is) coupled inside each internal step by the exact solve of
 * the wheel-rail loop, as wheelrail.cosim.coupled.CoupledSystem does by iteration.  Over one
 * step both are linear in the contact forces P at its end:
 *   track:   state = free + sum_j P_j R_j, w0 = w0_free + A_t P   (free: the track advanced
 *            with P_end = 0; R_j, A_t: its state and w0 from a zero state under unit forces
 *            e_j, per step size),
 *   vehicle: x_wheels = x_pred - S_v P   (wr_vehicle_predict: the Newmark prediction),
 * so P solves P_i = law(d_i - ((S_v + A_t) P)_i), d = x_pred - w0_free - z, with the contact
 * code of Vehicle.fmu (wr_contact.c: one wheel's Newton on the Hertz cubic, several wheels'
 * Newton with loss of contact, P >= 0).  Then the track's state is the free one plus the
 * responses to P (the track is advanced once a step), and the vehicle is corrected by P.  The start solves the loop at t = 0 as well: rest, P = law(-(A_0 P + z_0))
 * (A_0 the track's start response); static equilibrium, the vehicle's static forces on the
 * rails they deflect, by fixed-point iteration.
 *
 * Any host step H is taken in n = ceil(H/h) equal internal steps of H/n <= h (exactly H/h
 * steps of h when H is a whole multiple of it), on CoupledSystem's time grid; F_ext [N] is the
 * load on the body DOF, held over the host step at the value set before it (the "step-end"
 * input of wr_fmi2.c).  Each component sees its own table of values (generated: its FMU's
 * variables, fed from WheelRail.fmu's by wr_*_from).
 *
 * State: [track state, vehicle state, anchor_t, anchor_dt, k, iterations_last,
 *         iterations_total, steps, unconverged_steps].
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "wr_track.h"
#include "wr_vehicle.h"

/* Generated (wr_data.c): the component tables and where their values come from. */
extern const WrVar wr_track_vars[], wr_vehicle_vars[];
extern const int wr_track_n_vars, wr_vehicle_n_vars;
extern const int wr_track_from[], wr_vehicle_from[]; /* WheelRail.fmu's index of each row, or -1 */
extern const int wr_vehicle_n_wheels;
extern const int wr_vehicle_wheels[];

/* coupled.MAX_SUBSTEPS and _MULTIPLE_RTOL: at most this many internal steps per host step;
 * the slack when H is a whole multiple of the internal step. */
#define MAX_SUBSTEPS 1e6
#define MULTIPLE_RTOL 1e-9
/* The static start's fixed-point iteration: at most this many passes, done when the forces
 * change by at most STATIC_RTOL of their largest. */
#define MAX_STATIC 200
#define STATIC_RTOL 1e-15
enum { EXTRA = 7 }; /* anchor_t, anchor_dt, k and the four statistics */

typedef struct {
    void *tw, *vw;                 /* the components' work data */
    double *tv, *vv;               /* the components' values */
    int *from, n_tfrom, n_vfrom;   /* (row, WheelRail.fmu's index) pairs of the fed rows: track's, then vehicle's */
    int n, nt, nv, n_dofs, istep, iinit;
    int has_At;
    double hA, *keyA;              /* the step and track values A_t was made for */
    double *At, *R, *S, *d, *P, *u, *zero, *ts, *alt, *tout, *vout, *scratch; /* alt: a state between internal steps */
    int *nz, *n_nz;                /* per j: the ranges [a, b) of k with R_j[k] != 0, n_nz[j] (a, b) pairs */
} Work;

static int state_size(void) {
    return wr_track_model.state_size() + wr_vehicle_model.state_size() + EXTRA;
}

static void destroy(void *work) {
    Work *w = work;
    if (!w) return;
    if (w->tw) wr_track_model.destroy(w->tw);
    if (w->vw) wr_vehicle_model.destroy(w->vw);
    free(w->tv); free(w->vv); free(w->keyA); free(w->At); free(w->R); free(w->S); free(w->d); free(w->P); free(w->u);
    free(w->from); free(w->nz); free(w->n_nz); free(w->zero); free(w->ts); free(w->alt); free(w->tout); free(w->vout);
    free(w->scratch);
    free(w);
}

static double *zeros(size_t n) { return calloc(n ? n : 1, sizeof(double)); }

static void *create(const WrVar *vars, int n_vars, const char *resources, char *msg) {
    Work *w = calloc(1, sizeof *w);
    if (!w) return NULL;
    size_t n = (size_t)wr_track_n, nn = n * n;
    w->n = wr_track_n;
    w->nt = wr_track_model.state_size();
    w->nv = wr_vehicle_model.state_size();
    w->n_dofs = (w->nv - 2 * wr_vehicle_n_wheels) / 3;
    w->tw = wr_track_model.create(wr_track_vars, wr_track_n_vars, resources, msg);
    w->vw = w->tw ? wr_vehicle_model.create(wr_vehicle_vars, wr_vehicle_n_vars, resources, msg) : NULL;
    w->tv = zeros((size_t)wr_track_n_vars);
    w->vv = zeros((size_t)wr_vehicle_n_vars);
    w->keyA = zeros((size_t)wr_track_n_vars);
    w->At = zeros(nn), w->R = zeros(n * (size_t)w->nt), w->S = zeros(nn), w->d = zeros(n), w->P = zeros(n), w->u = zeros(n);
    w->zero = zeros((size_t)w->nt), w->ts = zeros((size_t)w->nt), w->alt = zeros((size_t)state_size());
    w->tout = zeros(3 * n), w->vout = zeros(n + (size_t)w->n_dofs);
    w->scratch = zeros(wr_contacts_scratch(w->n));
    w->from = calloc(2 * (size_t)(wr_track_n_vars + wr_vehicle_n_vars) + 1, sizeof(int));
    w->nz = calloc(n * (size_t)(w->nt + 1), sizeof(int)), w->n_nz = calloc(n, sizeof(int));
    if (!w->tw || !w->vw || !w->tv || !w->vv || !w->from || !w->nz || !w->n_nz || !w->keyA || !w->At || !w->R || !w->S
        || !w->d || !w->P || !w->u || !w->zero || !w->ts || !w->alt || !w->tout || !w->vout || !w->scratch) {
        destroy(w);
        return NULL;
    }
    for (int i = 0; i < wr_track_n_vars; i++) w->tv[i] = wr_track_vars[i].start;
    for (int i = 0; i < wr_vehicle_n_vars; i++) w->vv[i] = wr_vehicle_vars[i].start;
    for (int i = 0; i < wr_track_n_vars; i++)
        if (wr_track_from[i] >= 0) w->from[2 * w->n_tfrom] = i, w->from[2 * w->n_tfrom++ + 1] = wr_track_from[i];
    for (int i = 0, *v = w->from + 2 * w->n_tfrom; i < wr_vehicle_n_vars; i++)
        if (wr_vehicle_from[i] >= 0) v[2 * w->n_vfrom] = i, v[2 * w->n_vfrom++ + 1] = wr_vehicle_from[i];
    w->istep = wr_index_in(vars, n_vars, "step");
    w->iinit = wr_index_in(wr_vehicle_vars, wr_vehicle_n_vars, "initial");
    return w;
}

/* The components' values from WheelRail.fmu's; their arguments. */
static void components(const WrModelArgs *m, WrModelArgs *ta, WrModelArgs *va) {
    Work *w = m->work;
    const int *t = w->from, *v = w->from + 2 * w->n_tfrom;
    for (int k = 0; k < w->n_tfrom; k++) w->tv[t[2 * k]] = m->values[t[2 * k + 1]];
    for (int k = 0; k < w->n_vfrom; k++) w->vv[v[2 * k]] = m->values[v[2 * k + 1]];
    ta->values = w->tv, ta->work = w->tw;
    va->values = w->vv, va->work = w->vw;
}

static int check(const WrModelArgs *m, char *msg) {
    const Work *w = m->work;
    WrModelArgs ta, va;
    double h = m->values[w->istep];
    components(m, &ta, &va);
    if (!(isfinite(h) && h > 0.0)) {
        snprintf(msg, WR_MSG, "`step` must be finite and > 0 s, got %.17g", h);
        return WR_FAILED;
    }
    if (wr_track_model.check(&ta, msg) != WR_OK) return WR_FAILED;
    return wr_vehicle_model.check(&va, msg);
}

/* P with P_i = law(d_i - (S P)_i) (wr_contact.c); 0 if it has no finite solution. */
static int contact_forces(Work *w, const WrContact *c, const double *S, const double *d, double *P) {
    if (w->n == 1) P[0] = wr_implicit_contact(c, d[0], S[0]);
    else if (!wr_implicit_contacts(c, w->n, S, d, P, w->scratch)) return 0;
    for (int i = 0; i < w->n; i++)
        if (!isfinite(P[i])) return 0;
    return 1;
}

/* The track's w0 per unit force of each wheel (column j: P = e_j) from the start state
 * (h = 0) or over a step h from a zero state, with (R: n states, or NULL) those states. */
static void track_response(Work *w, const WrModelArgs *ta, double h, double *A, double *R, char *msg) {
    int n = w->n;
    for (int j = 0; j < n; j++) {
        double *to = R ? R + (size_t)j * (size_t)w->nt : w->ts;
        memset(w->u, 0, sizeof(double) * (size_t)n);
        w->u[j] = 1.0;
        if (h == 0.0) wr_track_model.initial(ta, w->u, to, msg);
        else wr_track_model.advance(ta, w->zero, w->u, 0.0, h, to, msg);
        wr_track_model.outputs(ta, to, w->tout);
        for (int i = 0; i < n; i++) A[i * n + j] = w->tout[i];
    }
}

/* The track at the start (or advanced over h from s0) under the forces P: its state ts and
 * outputs tout (w0, z, u_rail). */
static void track_at(Work *w, const WrModelArgs *ta, const double *s0, const double *P, double t_end, double h,
                     double *ts, char *msg) {
    if (h == 0.0) wr_track_model.initial(ta, P, ts, msg);
    else wr_track_model.advance(ta, s0, P, t_end, h, ts, msg);
    wr_track_model.outputs(ta, ts, w->tout);
}

static int initial(const WrModelArgs *m, const double *u, double *s, char *msg) {
    Work *w = m->work;
    WrModelArgs ta, va;
    int n = w->n, nt = w->nt, code;
    double F0 = u[0], *ts = s, *vs = s + nt, *extra = s + nt + w->nv;
    components(m, &ta, &va);
    WrContact c = wr_vehicle_contact(&va);
    track_response(w, &ta, 0.0, w->S, NULL, msg);                     /* A_0 */
    memset(w->P, 0, sizeof(double) * (size_t)n);
    track_at(w, &ta, NULL, w->P, 0.0, 0.0, ts, msg);            /* z_0 */
    if ((int)w->vv[w->iinit] == 1) { /* static: the vehicle's forces on the rails they deflect */
        int it = 0, done = 0;
        for (; it < MAX_STATIC && !done; it++) {
            double change = 0.0, scale = 0.0;
            track_at(w, &ta, NULL, w->P, 0.0, 0.0, ts, msg);
            if ((code = wr_vehicle_start(&va, w->tout + 2 * n, F0, vs, msg)) != WR_OK) return code;
            for (int i = 0; i < n; i++) {
                double P = vs[w->nv - n + i];
                change = fmax(change, fabs(P - w->P[i]));
                scale = fmax(scale, fabs(P));
                w->P[i] = P;
            }
            done = change <= STATIC_RTOL * scale;
        }
        if (!done) {
            snprintf(msg, WR_MSG, "the static start did not converge in %d passes", MAX_STATIC);
            return WR_FAILED;
        }
    } else if (c.law != PERMANENT) { /* rest: P = law(-u0), u0 = A_0 P + z_0 */
        for (int i = 0; i < n; i++) w->d[i] = -w->tout[2 * n + i];
        if (!contact_forces(w, &c, w->S, w->d, w->P)) {
            snprintf(msg, WR_MSG, "the start's contact system has no finite solution");
            return WR_FAILED;
        }
    } /* a permanent wheel at rest starts on the rail with P = 0 */
    track_at(w, &ta, NULL, w->P, 0.0, 0.0, ts, msg);
    if ((code = wr_vehicle_start(&va, w->tout + 2 * n, F0, vs, msg)) != WR_OK) return code;
    extra[0] = 0.0, extra[1] = m->values[w->istep], extra[2] = 0.0;
    extra[3] = 1.0, extra[4] = extra[5] = extra[6] = 0.0; /* one solve of the loop at the start */
    return WR_OK;
}

/* The runs of nonzero entries of each R_j, for the state's update (a mode that P_j does not
 * drive has R_j = 0 there: the continuous track's R_j are mostly zero, their nonzeros in a few
 * runs of modes); every entry in one (dense: the discrete track's, made every step) when !sparse. */
static void nonzeros(Work *w, int sparse) {
    for (int j = 0; j < w->n; j++) {
        const double *Rj = w->R + (size_t)j * (size_t)w->nt;
        int *nz = w->nz + (size_t)j * (size_t)(w->nt + 1), c = 0; /* at most (nt + 1) / 2 runs */
        for (int k = 0; k < w->nt; k++) {
            int on = !sparse || Rj[k] != 0.0;
            if (on && (c == 0 || nz[2 * c - 1] != k)) nz[2 * c] = k, nz[2 * c++ + 1] = k + 1; /* a new run */
            else if (on) nz[2 * c - 1] = k + 1;
        }
        w->n_nz[j] = c;
    }
}

/* A_t and R of step h from the track state ts, kept while h and the track's values stay (the
 * discrete track's depend on the wheels' positions: made every step). */
static const double *step_compliance(Work *w, const WrModelArgs *ta, const double *ts, double h, char *msg) {
    size_t size = sizeof(double) * (size_t)wr_track_n_vars;
    if (wr_track_discrete()) {
        wr_track_step_response(ta, ts, h, w->At, w->R);
        if (!w->has_At) nonzeros(w, 0);
        w->has_At = 1;
        return w->At;
    }
    if (!w->has_At || w->hA != h || memcmp(w->keyA, w->tv, size) != 0) {
        track_response(w, ta, h, w->At, w->R, msg);
        nonzeros(w, 1);
        w->hA = h;
        memcpy(w->keyA, w->tv, size);
        w->has_At = 1;
    }
    return w->At;
}

/* One internal step of the track and vehicle states ts0, vs0 into ts, vs (other arrays) to
 * t_end = t + h under F_end on the body. */
static int coupled_step(Work *w, const WrModelArgs *ta, const WrModelArgs *va, const double *ts0, const double *vs0,
                        double *ts, double *vs, double t_end, double h, double F_end, char *msg) {
    int n = w->n, nt = w->nt, code;
    const double *At = step_compliance(w, ta, ts0, h, msg), *Sv;
    WrContact c = wr_vehicle_contact(va);
    if ((code = wr_vehicle_predict(va, vs0, h, F_end, vs, &Sv, msg)) != WR_OK) return code;
    memset(w->P, 0, sizeof(double) * (size_t)n);
    track_at(w, ta, ts0, w->P, t_end, h, ts, msg);                /* the free track: P_end = 0 */
    for (int i = 0; i < n; i++) {
        w->d[i] = vs[wr_vehicle_wheels[i]] - w->tout[i] - w->tout[n + i];
        for (int j = 0; j < n; j++) w->S[i * n + j] = Sv[i * n + j] + At[i * n + j];
    }
    if (!contact_forces(w, &c, w->S, w->d, w->P)) {
        snprintf(msg, WR_MSG, "the wheel-rail contact system has no finite solution for h = %.17g s", h);
        return WR_REFUSED;
    }
    for (int i = 0; i < n; i++) { /* the rail under each wheel: w0_free + A_t P + z */
        double acc = w->tout[i];
        for (int j = 0; j < n; j++) acc += At[i * n + j] * w->P[j];
        w->u[i] = acc + w->tout[n + i];
    }
    /* the track's state: free + sum_j P_j R_j, summed in j's order for each k (as one pass per
     * k would), one pass per j over R_j's nonzero entries (a zero one adds P_j 0 = 0) */
    for (int j = 0; j < n; j++) {
        const double Pj = w->P[j], *Rj = w->R + (size_t)j * (size_t)nt;
        const int *nz = w->nz + (size_t)j * (size_t)(nt + 1);
        for (int c = 0; c < w->n_nz[j]; c++)
            for (int k = nz[2 * c]; k < nz[2 * c + 1]; k++) ts[k] += Pj * Rj[k];
    }
    wr_vehicle_correct(va, vs, w->u, w->P);
    return WR_OK;
}

static int advance(const WrModelArgs *m, const double *s0, const double *u_end, double t_end, double H,
                   double *s1, char *msg) {
    Work *w = m->work;
    WrModelArgs ta, va;
    double h = m->values[w->istep], dt, *extra = s1 + w->nt + w->nv;
    long steps;
    (void)t_end;
    components(m, &ta, &va);
    memcpy(extra, s0 + w->nt + w->nv, sizeof(double) * EXTRA);
    if (H / h > MAX_SUBSTEPS * (1.0 + MULTIPLE_RTOL)) {
        snprintf(msg, WR_MSG, "the communication step %.17g s would take more than %g internal steps of %.17g s; "
                 "take shorter communication steps", H, MAX_SUBSTEPS, h);
        return WR_REFUSED;
    }
    steps = (long)nearbyint(H / h); /* CoupledSystem.substeps */
    if (steps >= 1 && fabs(steps * h - H) <= MULTIPLE_RTOL * fmax(fabs(steps * h), fabs(H))) {
        dt = h;
    } else {
        steps = (long)ceil(H / h);
        dt = H / (double)steps;
    }
    if (dt != extra[1]) { /* a new grid from the current time */
        extra[0] = extra[0] + extra[2] * extra[1];
        extra[1] = dt, extra[2] = 0.0;
    }
    for (long j = 0; j < steps; j++) { /* s0 to s1, or (several steps) through alt, the last into s1 */
        double t = extra[0] + (extra[2] + (double)j) * dt, *to = (steps - 1 - j) % 2 == 0 ? s1 : w->alt;
        const double *from = j == 0 ? s0 : to == s1 ? w->alt : s1;
        int code = coupled_step(w, &ta, &va, from, from + w->nt, to, to + w->nt, t + dt, dt, u_end[0], msg);
        if (code != WR_OK) return code;
    }
    extra[2] += (double)steps;
    extra[3] = 1.0, extra[4] += (double)steps, extra[5] += (double)steps;
    return WR_OK;
}

/* Outputs in table order: P, w0, z, u_rail (per contact), w[1..n_dofs], the statistics. */
static void outputs(const WrModelArgs *m, const double *s, double *out) {
    Work *w = m->work;
    WrModelArgs ta, va;
    int n = w->n;
    components(m, &ta, &va);
    wr_track_model.outputs(&ta, s, w->tout);
    wr_vehicle_model.outputs(&va, s + w->nt, w->vout);
    memcpy(out, w->vout, sizeof(double) * (size_t)n);
    memcpy(out + n, w->tout, sizeof(double) * (size_t)(3 * n));
    memcpy(out + 4 * n, w->vout + n, sizeof(double) * (size_t)w->n_dofs);
    memcpy(out + 4 * n + w->n_dofs, s + w->nt + w->nv + 3, sizeof(double) * 4);
}

const WrModel wr_coupled_model = {state_size, create, destroy, check, initial, advance, outputs};
