/* The rail gauges' wavenumber modes stepped through a force history, compiled.
 *
 * The same recurrence as track_model.observation.ModalRing.outputs (numpy), whose docstrings
 * define it; Python (wheelrail/io/ring_recurrence.py) computes every coefficient, this file only
 * runs the loop.  Per sample n of the block, for every mode k (complex values split into re/im
 * arrays of length n_k, so that the loops vectorise):
 *
 *   C_k   = sum_j P[n, j] Ea[j, k]                          the modal force C(P_n)
 *   s+-_k = A+-_k s+-_k + G0+-_k C_k(P_{n-1}) + G1+-_k C_k   the exact first-order-hold step
 *   ph_k  = ph_k rot_k, or e^{i lam_im_k t_n} every refresh_every samples (n counted from the
 *           history's start)
 *   out[n, r] = sum_k Re(W[r, k] ph_k (s+_k - s-_k)) - Re(W_kappa[r, k] ph_k C_k)
 *
 * with the step's coefficients taken from table row step_of[n] (-1 for the history's first
 * sample, which is not a step).  The modes are taken in chunks of CHUNK, each through all the
 * block's samples, so that a chunk's coefficients stay in cache; the sums over k are split
 * over four partial sums per chunk, so they add in another order than numpy's (the results
 * agree to ~1e-14 relative; tests/test_ring_recurrence.py).
 *
 * C99 and libm only.  No global state: every array is the caller's; nothing can fail.
 */
#include <math.h>
#include <stddef.h>
#include <stdint.h>

#if defined(__GNUC__) && defined(__x86_64__) && defined(__linux__) && !defined(__clang__)
/* AVX2 where the CPU has it (selected once at load), SSE2 otherwise: the same operations in the
   same order, no FMA contraction (-std=c99), so the same bits either way. */
#define WR_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define WR_CLONES
#endif

#if defined(__GNUC__)
#define WR_EXPORT __attribute__((visibility("default")))
#else
#define WR_EXPORT
#endif

#define CHUNK 256
/* Rows of a step size's coefficient table, each n_k long. */
enum { A_P, A_PI, A_M, A_MI, G0_P, G0_PI, G0_M, G0_MI, G1_P, G1_PI, G1_M, G1_MI, ROT, ROT_I, N_COEF };
/* Rows of the state, each n_k long: s+, s-, the phase, the previous sample's C. */
enum { SP, SP_I, SM, SM_I, PH, PH_I, CP, CP_I, N_STATE };

/* s = A s + G0 c0 + G1 c1 over m modes (complex, re/im split). */
static inline void step_sign(long m, double *restrict sr, double *restrict si, const double *restrict Ar,
                             const double *restrict Ai, const double *restrict G0r, const double *restrict G0i,
                             const double *restrict G1r, const double *restrict G1i, const double *restrict c0r,
                             const double *restrict c0i, const double *restrict c1r, const double *restrict c1i)
{
    for (long k = 0; k < m; k++) {
        double a = sr[k], b = si[k];
        double nr = Ar[k] * a - Ai[k] * b, ni = Ar[k] * b + Ai[k] * a;
        nr += G0r[k] * c0r[k] - G0i[k] * c0i[k];
        ni += G0r[k] * c0i[k] + G0i[k] * c0r[k];
        nr += G1r[k] * c1r[k] - G1i[k] * c1i[k];
        ni += G1r[k] * c1i[k] + G1i[k] * c1r[k];
        sr[k] = nr;
        si[k] = ni;
    }
}

/* c = sum_j p[j] Ea[j] over m modes. */
static inline void modal_force(long m, long n_c, long n_k, const double *restrict p, const double *restrict Er,
                               const double *restrict Ei, double *restrict cr, double *restrict ci)
{
    for (long k = 0; k < m; k++) {
        cr[k] = 0.0;
        ci[k] = 0.0;
    }
    for (long j = 0; j < n_c; j++) {
        const double pj = p[j], *restrict er = Er + j * n_k, *restrict ei = Ei + j * n_k;
        for (long k = 0; k < m; k++) {
            cr[k] += pj * er[k];
            ci[k] += pj * ei[k];
        }
    }
}

/* x1 = ph (s+ - s-), x2 = ph c over m modes. */
static inline void weighted(long m, const double *restrict st, long n_k, const double *restrict cr,
                            const double *restrict ci, double *restrict x1r, double *restrict x1i,
                            double *restrict x2r, double *restrict x2i)
{
    const double *restrict spr = st + SP * n_k, *restrict spi = st + SP_I * n_k;
    const double *restrict smr = st + SM * n_k, *restrict smi = st + SM_I * n_k;
    const double *restrict phr = st + PH * n_k, *restrict phi = st + PH_I * n_k;
    for (long k = 0; k < m; k++) {
        double dr = spr[k] - smr[k], di = spi[k] - smi[k];
        x1r[k] = dr * phr[k] - di * phi[k];
        x1i[k] = dr * phi[k] + di * phr[k];
        x2r[k] = phr[k] * cr[k] - phi[k] * ci[k];
        x2i[k] = phr[k] * ci[k] + phi[k] * cr[k];
    }
}

/* sum_k Re(w_k x1_k) - Re(v_k x2_k) over m modes, four partial sums. */
static inline double row_sum(long m, const double *restrict x1r, const double *restrict x1i,
                             const double *restrict x2r, const double *restrict x2i, const double *restrict wr,
                             const double *restrict wi, const double *restrict vr, const double *restrict vi)
{
    double acc[4] = {0.0, 0.0, 0.0, 0.0};
    long k = 0;
    for (; k + 4 <= m; k += 4)
        for (int q = 0; q < 4; q++)
            acc[q] += (x1r[k + q] * wr[k + q] - x1i[k + q] * wi[k + q]) -
                      (x2r[k + q] * vr[k + q] - x2i[k + q] * vi[k + q]);
    for (; k < m; k++)
        acc[0] += (x1r[k] * wr[k] - x1i[k] * wi[k]) - (x2r[k] * vr[k] - x2i[k] * vi[k]);
    return (acc[0] + acc[1]) + (acc[2] + acc[3]);
}

/* The phase: rotated by one step, or recomputed exactly. */
static inline void advance_phase(long m, double *restrict phr, double *restrict phi, const double *restrict rr,
                                 const double *restrict ri, const double *restrict lam_im, double t, int exact)
{
    if (exact) {
        for (long k = 0; k < m; k++) {
            double x = lam_im[k] * t;
            phr[k] = cos(x);
            phi[k] = sin(x);
        }
        return;
    }
    for (long k = 0; k < m; k++) {
        double qr = phr[k] * rr[k] - phi[k] * ri[k], qi = phr[k] * ri[k] + phi[k] * rr[k];
        phr[k] = qr;
        phi[k] = qi;
    }
}

/* One chunk of modes [k0, k0 + m) through the block's n_steps samples, adding to out. */
WR_CLONES static void chunk_steps(long k0, long m, long n_k, long n_c, long n_rows, const double *Ea_re,
                               const double *Ea_im, const double *coef, const double *lam_im, const double *W_re,
                               const double *W_im, const double *WK_re, const double *WK_im, double *state,
                               long n_steps, const double *P, const int64_t *step_of, const double *t, long first,
                               long refresh_every, double *out)
{
    double cr[CHUNK], ci[CHUNK], x1r[CHUNK], x1i[CHUNK], x2r[CHUNK], x2i[CHUNK];
    double *st = state + k0;
    for (long i = 0; i < n_steps; i++) {
        const int64_t kind = step_of[i];
        const double *c = kind >= 0 ? coef + kind * N_COEF * n_k + k0 : NULL;
        modal_force(m, n_c, n_k, P + i * n_c, Ea_re + k0, Ea_im + k0, cr, ci);
        if (c) {
            step_sign(m, st + SP * n_k, st + SP_I * n_k, c + A_P * n_k, c + A_PI * n_k, c + G0_P * n_k,
                      c + G0_PI * n_k, c + G1_P * n_k, c + G1_PI * n_k, st + CP * n_k, st + CP_I * n_k, cr, ci);
            step_sign(m, st + SM * n_k, st + SM_I * n_k, c + A_M * n_k, c + A_MI * n_k, c + G0_M * n_k,
                      c + G0_MI * n_k, c + G1_M * n_k, c + G1_MI * n_k, st + CP * n_k, st + CP_I * n_k, cr, ci);
        }
        double *cpr = st + CP * n_k, *cpi = st + CP_I * n_k;
        for (long k = 0; k < m; k++) {
            cpr[k] = cr[k];
            cpi[k] = ci[k];
        }
        const int exact = (first + i) % refresh_every == 0;
        if (exact || c)
            advance_phase(m, st + PH * n_k, st + PH_I * n_k, c ? c + ROT * n_k : NULL, c ? c + ROT_I * n_k : NULL,
                          lam_im + k0, t[i], exact);
        weighted(m, st, n_k, cr, ci, x1r, x1i, x2r, x2i);
        for (long r = 0; r < n_rows; r++)
            out[i * n_rows + r] += row_sum(m, x1r, x1i, x2r, x2i, W_re + r * n_k + k0, W_im + r * n_k + k0,
                                           WK_re + r * n_k + k0, WK_im + r * n_k + k0);
    }
}

/* The block's n_steps samples (the history's samples first .. first + n_steps - 1): P (n_steps,
 * n_c), t (n_steps), step_of (n_steps) the coefficient row of the step into each sample; the
 * state (N_STATE, n_k) advanced in place; out (n_steps, n_rows) overwritten.  Coefficients:
 * Ea (n_c, n_k), coef (step sizes, N_COEF, n_k), lam_im (n_k), W and W_kappa (n_rows, n_k). */
WR_EXPORT void wr_ring_steps(long n_k, long n_c, long n_rows, const double *Ea_re, const double *Ea_im, const double *coef,
                   const double *lam_im, const double *W_re, const double *W_im, const double *WK_re,
                   const double *WK_im, double *state, long n_steps, const double *P, const int64_t *step_of,
                   const double *t, long first, long refresh_every, double *out)
{
    for (long i = 0; i < n_steps * n_rows; i++)
        out[i] = 0.0;
    for (long k0 = 0; k0 < n_k; k0 += CHUNK)
        chunk_steps(k0, n_k - k0 < CHUNK ? n_k - k0 : CHUNK, n_k, n_c, n_rows, Ea_re, Ea_im, coef, lam_im, W_re,
                    W_im, WK_re, WK_im, state, n_steps, P, step_of, t, first, refresh_every, out);
}
