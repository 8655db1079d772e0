/*
 * The standalone Track.fmu's parts shared by the rail response (wr_track.c) and the
 * irregularities under the wheels (wr_irregularity.c).  C99 and libm only.
 */
#ifndef WR_TRACK_H
#define WR_TRACK_H

#include <complex.h>

#include "wr_fmu.h"

/* Generated (wr_data.c): the contacts of the build. */
extern const int wr_track_n;                 /* contacts */
extern const double wr_track_trailing[];     /* a_i [m]: how far contact i trails contact 1 */

#define WR_PI 3.14159265358979323846

/* Table indices of the irregularity parameters (-1: absent). */
typedef struct {
    int iv, ie, ix1, ix2, iwl, iradius, iramp;
    int *ilength, *idepth, *ix0;   /* per contact: flat_length[i], flat_depth[i], flat_x0[i] */
} WrIrregularity;

/* The indices in the table vars[n_vars] for wr_track_n contacts; 0 if out of memory. */
int wr_irregularity_init(WrIrregularity *irr, const WrVar *vars, int n_vars);
void wr_irregularity_free(WrIrregularity *irr);
/* WR_OK, or WR_FAILED with msg naming the invalid parameter. */
int wr_irregularity_check(const double *values, const WrIrregularity *irr, char *msg);
/* z [m] under contact i at time t: the rail's irregularity at x_i = v t - a_i plus the wheel's flat. */
double wr_irregularity_z(const double *values, const WrIrregularity *irr, int i, double t);

/* The first-order-hold step of a mode x' = p x + P (wr_track.c; pole_residue.foh_coefficients):
 * x(t+h) = E x + G0 P(t) + G1 P(t+h), E = e^z, G0 = h (phi1 - phi2)(z), G1 = h phi2(z), z = p h. */
void wr_foh(double complex p, double h, double complex *E, double complex *G0, double complex *G1);

/* Whether the build's track is the discretely supported one (wr_discrete.c): its response
 * over a step depends on the wheels' positions, so WheelRail.fmu asks for it every step. */
int wr_track_discrete(void);
/* The discrete track over a step h from state s0: A (n x n) = d w0_i / d P_end_j [m/N] and the
 * states R_j (n of them, one track state each) with the end state = the one with P_end = 0
 * plus sum_j P_j R_j. */
void wr_track_step_response(const WrModelArgs *m, const double *s0, double h, double *A, double *R);

/* The tabulated irregularities (wr_profile.c): whether the build has them, and z [m] at x [m]. */
int wr_has_profile(void);
int wr_has_random(void);
double wr_profile_z_at(double x);
double wr_random_z_at(double x);

#endif /* WR_TRACK_H */
