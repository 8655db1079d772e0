/*
 * Track.fmu's tabulated irregularities, each evaluated as in Python from data the builder
 * writes (wr_data.c):
 *   a measured profile (track_model/irregularity.py, ProfileIrregularity): samples x_k, z_k,
 *     linear interpolation as numpy.interp, 0 outside [x_0, x_n-1];
 *   a random realisation of a track spectrum (track_model/random_irregularity.py):
 *     GriddedIrregularity's cubic Hermite interpolation of z and h z' on its grid, and outside
 *     it RandomIrregularity's direct sum of a_j cos(2 pi (f_j x + phi_j)), the cosine from its
 *     exact reduction to [-1/4, 1/4] turn and the odd Taylor polynomial, the harmonics summed
 *     in order; only + - * / and rint, so the same bits as the Python.
 */
#include <math.h>

#include "wr_track.h"

/* Generated (wr_data.c). */
extern const int wr_profile_n;                       /* samples; 0: no profile */
extern const double wr_profile_x[], wr_profile_z[];  /* [m], x increasing */
extern const int wr_random_n;                        /* harmonics; 0: no random irregularity */
extern const double wr_random_freq[], wr_random_turns[], wr_random_amp[]; /* [1/m], [turns], [m] */
extern const int wr_random_n_coeffs;
extern const double wr_random_coeffs[];              /* -sin(2 pi b) = b sum_k c_k (b^2)^k */
extern const int wr_grid_n;                          /* grid points */
extern const double wr_grid_start, wr_grid_end, wr_grid_step; /* [m] */
extern const double wr_grid_z[], wr_grid_dz[];       /* z_k and h z'(x_k) [m] */

int wr_has_profile(void) { return wr_profile_n > 0; }
int wr_has_random(void) { return wr_random_n > 0; }

double wr_profile_z_at(double x) {
    int lo = 0, hi = wr_profile_n - 1;
    if (!(x >= wr_profile_x[0] && x <= wr_profile_x[hi])) return 0.0;
    if (x == wr_profile_x[hi]) return wr_profile_z[hi];
    while (hi - lo > 1) { /* x_lo <= x < x_hi */
        int mid = lo + (hi - lo) / 2;
        if (wr_profile_x[mid] <= x) lo = mid;
        else hi = mid;
    }
    double slope = (wr_profile_z[lo + 1] - wr_profile_z[lo]) / (wr_profile_x[lo + 1] - wr_profile_x[lo]);
    return slope * (x - wr_profile_x[lo]) + wr_profile_z[lo];
}

/* cos(2 pi t), random_irregularity._cos_turns. */
static double cos_turns(double t) {
    double r = fabs(t - rint(t)) - 0.25, w = r * r;
    double c = wr_random_coeffs[wr_random_n_coeffs - 1];
    for (int k = wr_random_n_coeffs - 2; k >= 0; k--) {
        c *= w;
        c += wr_random_coeffs[k];
    }
    return c * r;
}

/* RandomIrregularity.__call__: the running sum of the harmonics. */
static double random_sum(double x) {
    double total = 0.0;
    for (int j = 0; j < wr_random_n; j++) {
        double t = wr_random_freq[j] * x;
        t += wr_random_turns[j];
        double term = cos_turns(t) * wr_random_amp[j];
        total = j == 0 ? term : total + term;
    }
    return total;
}

double wr_random_z_at(double x) {
    double a = wr_grid_start, h = wr_grid_step;
    if (!(a <= x && x <= wr_grid_end)) return random_sum(x);
    int k = (int)((x - a) / h);
    if (k > wr_grid_n - 2) k = wr_grid_n - 2;
    double s = (x - (a + k * h)) / h, s1 = 1.0 - s;
    return s1 * s1 * ((1.0 + 2.0 * s) * wr_grid_z[k] + s * wr_grid_dz[k])
           + s * s * ((3.0 - 2.0 * s) * wr_grid_z[k + 1] - s1 * wr_grid_dz[k + 1]);
}
