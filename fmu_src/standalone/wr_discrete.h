/*
 * The discretely supported track in the standalone Track.fmu (wr_discrete.c): the ring's
 * modes, read at instantiation from the FMU's resources/ring.bin (written by
 * fmu_src/standalone_discrete.py), stepped as track_model/discrete/moving.py's
 * DiscreteMovingResponse.  The ring's data is read-only and lives outside the FMU state; the
 * state part of the track is [x, Re y_1, Im y_1, ..., Re y_K, Im y_K], x the position of
 * contact 1 [m] past a sleeper.  C99 and libm only.
 */
#ifndef WR_DISCRETE_H
#define WR_DISCRETE_H

#include <stddef.h>

/* Generated (wr_data.c): the ring of the build (0 modes: a continuous track). */
extern const int wr_discrete_n_modes, wr_discrete_n_el, wr_discrete_n_bays;
extern const unsigned long long wr_discrete_sum1, wr_discrete_sum2; /* the file's checksum */

/* The name of the ring's file in the FMU's resources. */
#define WR_RING_FILE "ring.bin"

typedef struct WrRing WrRing;

/* Doubles of the ring's part of the track state: 1 + 2 K. */
int wr_ring_state_size(void);
/* The ring of resources/ring.bin for n contacts trailing contact 1 by trailing[i] [m];
 * `resources` is the FMI resource location (a file: URI, or a folder path).  NULL, with msg
 * saying why (no resource location, missing or wrong file, out of memory), on failure. */
WrRing *wr_ring_load(const char *resources, int n, const double *trailing, char *msg);
void wr_ring_free(WrRing *ring);
/* The state at t = 0, contact 1 at x0 [m]: static equilibrium under P [N] (preload) or rest. */
void wr_ring_initial(WrRing *ring, double x0, int preload, const double *P, double *rs);
/* The state h [s] later at speed v [m/s], the forces linear from P_start to P_end [N]. */
void wr_ring_advance(WrRing *ring, const double *rs0, double v, const double *P_start, const double *P_end,
                     double h, double *rs1);
/* w0_i [m] under each contact for state rs and the current forces P [N]. */
void wr_ring_deflections(WrRing *ring, const double *rs, const double *P, double *w0);
/* Over a step h [s] from rs0 at speed v: A (n x n, row-major) = d w_i(t + h) / d P_end_j [m/N]
 * and, per contact j, R[j * stride ..] the ring state's response to P_end = e_j (x slot 0):
 * the end state is the one with P_end = 0 plus sum_j P_j R_j (what WheelRail.fmu solves with). */
void wr_ring_step_response(WrRing *ring, const double *rs0, double v, double h, double *A, double *R,
                           size_t stride);

#endif /* WR_DISCRETE_H */
