/*
 * Track.fmu's irregularities under the wheels, as track_model/track.py's outputs: wheel i at
 * x_i = v t - a_i sees the rail's irregularity z(x_i) -- the corrugation of Eq. 18
 * (track_model/irregularity.py, Corrugation) or a measured profile, plus a random realisation
 * faded in over psd_ramp by a raised cosine (RampedIrregularity; the tables: wr_profile.c) --
 * plus its own wheel flat
 * (track_model/wheel_flat.py, WheelFlat: a haversine dip of depth d, default L^2/(16 R), every
 * revolution 2 pi R from x0 on).  The same operations in the same order as the Python, so
 * the same libm gives the same bits.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "wr_track.h"

/* WheelFlat.MAX_DEPTH_RATIO: the deepest flat as a fraction of the radius. */
#define MAX_DEPTH_RATIO 0.05

int wr_irregularity_init(WrIrregularity *irr, const WrVar *vars, int n_vars) {
    char name[64];
    size_t n = (size_t)wr_track_n;
    irr->iv = wr_index_in(vars, n_vars, "v");
    irr->ie = wr_index_in(vars, n_vars, "e");
    irr->ix1 = wr_index_in(vars, n_vars, "x_z1");
    irr->ix2 = wr_index_in(vars, n_vars, "x_z2");
    irr->iwl = wr_index_in(vars, n_vars, "wavelength");
    irr->iradius = wr_index_in(vars, n_vars, "wheel_radius");
    irr->iramp = wr_index_in(vars, n_vars, "psd_ramp");
    irr->ilength = calloc(n, sizeof(int));
    irr->idepth = calloc(n, sizeof(int));
    irr->ix0 = calloc(n, sizeof(int));
    if (!irr->ilength || !irr->idepth || !irr->ix0) return 0;
    for (int i = 0; i < wr_track_n; i++) {
        snprintf(name, sizeof name, "flat_length[%d]", i + 1);
        irr->ilength[i] = wr_index_in(vars, n_vars, name);
        snprintf(name, sizeof name, "flat_depth[%d]", i + 1);
        irr->idepth[i] = wr_index_in(vars, n_vars, name);
        snprintf(name, sizeof name, "flat_x0[%d]", i + 1);
        irr->ix0[i] = wr_index_in(vars, n_vars, name);
    }
    return 1;
}

void wr_irregularity_free(WrIrregularity *irr) {
    free(irr->ilength);
    free(irr->idepth);
    free(irr->ix0);
}

static double value(const double *values, int index, double otherwise) {
    return index >= 0 ? values[index] : otherwise;
}

/* The flat's depth: flat_depth[i], or L^2/(16 R) for 0. */
static double flat_depth(const double *values, const WrIrregularity *irr, int i, double L, double R) {
    double d = value(values, irr->idepth[i], 0.0);
    return d != 0.0 ? d : L * L / (16.0 * R);
}

static int check_flat(const double *values, const WrIrregularity *irr, int i, char *msg) {
    double L = value(values, irr->ilength[i], 0.0), R = value(values, irr->iradius, 1.0);
    double d0 = value(values, irr->idepth[i], 0.0), x0 = value(values, irr->ix0[i], 0.0);
    int k = i + 1;
    if (!(isfinite(L) && L >= 0.0)) {
        snprintf(msg, WR_MSG, "`flat_length[%d]` must be finite and >= 0 m (0 = no flat), got %.17g", k, L);
        return WR_FAILED;
    }
    if (L == 0.0) return WR_OK;
    if (!(isfinite(R) && R > 0.0)) {
        snprintf(msg, WR_MSG, "`wheel_radius` must be finite and > 0 m, got %.17g", R);
        return WR_FAILED;
    }
    if (!(L < 2.0 * WR_PI * R)) {
        snprintf(msg, WR_MSG, "`flat_length[%d]` must be < 2 pi wheel_radius = %g m, got %.17g", k, 2.0 * WR_PI * R, L);
        return WR_FAILED;
    }
    if (!(isfinite(d0) && d0 >= 0.0)) {
        snprintf(msg, WR_MSG, "`flat_depth[%d]` must be finite and >= 0 m (0 = L^2/(16 R)), got %.17g", k, d0);
        return WR_FAILED;
    }
    double d = flat_depth(values, irr, i, L, R);
    if (!(d <= MAX_DEPTH_RATIO * R)) {
        snprintf(msg, WR_MSG, "`flat_depth[%d]`%s must be <= wheel_radius/20 = %g m, got %.17g", k,
                 d0 == 0.0 ? " = flat_length^2/(16 wheel_radius)" : "", MAX_DEPTH_RATIO * R, d);
        return WR_FAILED;
    }
    if (!isfinite(x0)) {
        snprintf(msg, WR_MSG, "`flat_x0[%d]` must be a finite position in m, got %.17g", k, x0);
        return WR_FAILED;
    }
    return WR_OK;
}

int wr_irregularity_check(const double *values, const WrIrregularity *irr, char *msg) {
    double e = values[irr->ie], x1 = values[irr->ix1], x2 = values[irr->ix2], wl = values[irr->iwl];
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
    double ramp = value(values, irr->iramp, 0.0);
    if (wr_has_random() && !(isfinite(ramp) && ramp >= 0.0)) {
        snprintf(msg, WR_MSG, "`psd_ramp` must be finite and >= 0 m, got %.17g", ramp);
        return WR_FAILED;
    }
    for (int i = 0; i < wr_track_n; i++)
        if (check_flat(values, irr, i, msg) != WR_OK) return WR_FAILED;
    return WR_OK;
}

/* Eq. 18: z = -(e/2) (1 - cos(2 pi x / wavelength)) on [x_z1, x_z2], else 0. */
static double corrugation(const double *values, const WrIrregularity *irr, double x) {
    double e = values[irr->ie];
    if (x < values[irr->ix1] || x > values[irr->ix2] || e == 0.0) return 0.0;
    return -0.5 * e * (1.0 - cos(2.0 * WR_PI * x / values[irr->iwl]));
}

/* WheelFlat.__call__: z at wheel position x, 0 before x0, then every circumference. */
static double flat(const double *values, const WrIrregularity *irr, int i, double x) {
    double L = value(values, irr->ilength[i], 0.0);
    if (L == 0.0) return 0.0;
    double R = values[irr->iradius], x0 = value(values, irr->ix0[i], 0.0);
    if (x < x0) return 0.0;
    double s = fmod(x - x0, 2.0 * WR_PI * R);
    if (!(0.0 <= s && s <= L)) return 0.0;
    return 0.5 * flat_depth(values, irr, i, L, R) * (1.0 - cos(2.0 * WR_PI * s / L));
}

/* The random realisation faded in from x = 0 over psd_ramp (RampedIrregularity; 0 = not). */
static double random_part(const double *values, const WrIrregularity *irr, double x) {
    double length = value(values, irr->iramp, 0.0);
    if (length <= 0.0) return wr_random_z_at(x);
    if (x <= 0.0) return 0.0;
    if (x >= length) return wr_random_z_at(x);
    return 0.5 * (1.0 - cos(WR_PI * x / length)) * wr_random_z_at(x);
}

double wr_irregularity_z(const double *values, const WrIrregularity *irr, int i, double t) {
    double x = values[irr->iv] * t - wr_track_trailing[i];
    double z = wr_has_profile() ? wr_profile_z_at(x) : corrugation(values, irr, x);
    if (wr_has_random()) z += random_part(values, irr, x);
    if (irr->ilength[i] >= 0) z += flat(values, irr, i, x);
    return z;
}
