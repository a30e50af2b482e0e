/* The linear sweep's runs at one speed in one pass (linear_kernel.py; the numpy reference is
 * sweeps.linear_peak_sweep with NLG_LINEAR_KERNEL=numpy: lti.ModalStepper.response + _exact_peaks).
 *
 * For each run (one runway's roll moment grid, all runs on one grid): the input u = M(V t_k) and
 * u' = V M'(V t_k) by cubic Hermite read-back of the grid (track_grid.hermite_basis/hermite_read),
 * faded in by the quintic smoothstep of sweeps.SettledStart.fade (sweep_pass.h, shared with free play);
 * the exact modal recursion eta_{k+1} = p eta_k + G . (u_k, u_{k+1}, h u'_k, h u'_{k+1}) of lti.ModalStepper (complex modes,
 * conjugate pairs carried once, y'' = Re(w . eta) + d u); the peak of |y''| from sample `first` on,
 * raised to the exact maximum on DENSE sub-points of the steps beside every sampled local maximum above
 * `threshold` of the run's sampled maximum (sweeps._exact_peaks); and the count of samples whose grid
 * point below x has a mean curvature >= `unloaded` (roll_moment_grid.unloaded_count).
 * One pass: the candidate crests are kept against the running maximum (a superset), with the modal
 * states of their two steps, and filtered by the final maximum at the end.
 * Arithmetic in the order of the numpy reference where it is elementwise (input, fade, peaks); the
 * recursion sums in another order than lfilter's real filters (results agree to rounding).
 * Built as an otherwise empty extension module by nlg_sim_pkg/setup.py, as the free-play kernel. */
#include <Python.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "sweep_pass.h"

#define MAX_MODES 16
#define WIDTH 6  /* M == WIDTH (linear_kernel.py pads fewer modes with zero tables) is stepped at this fixed width,
                   which the compiler vectorises and unrolls */

typedef struct {
  int64_t count, modes, points;     /* grid points; modes M; dense sub-points P */
  double spacing, speed, step, ramp_in, feedthrough, threshold, unloaded;
  const double *pole_re, *pole_im;  /* (M) */
  const double *gain_re, *gain_im;  /* (4, M) on (u_k, u_{k+1}, h u'_k, h u'_{k+1}) */
  const double *weight_re, *weight_im;  /* (M) */
  const double *decay_re, *decay_im;    /* (P, M) */
  const double *dense_input;            /* (P, 4) on the Hermite coefficients (a0..a3) */
} linear_system;

/* sweeps.refined_peak of the exact y'' on the P sub-points of a step from modal state (re, im) */
static double step_peak(const linear_system *s, const double *re, const double *im, double u0, double u1,
                        double du0, double du1) {
  double a[4];
  hermite_step(u0, u1, du0, du1, s->step, a);
  double magnitude[64] = {0};
  int64_t P = s->points, M = s->modes;
  for (int64_t p = 0; p < P; ++p) {
    double y = 0.0;
    for (int64_t m = 0; m < M; ++m) y += re[m] * s->decay_re[p * M + m] - im[m] * s->decay_im[p * M + m];
    double forced = 0.0;
    for (int j = 0; j < 4; ++j) forced += a[j] * s->dense_input[p * 4 + j];
    magnitude[p] = fabs(y + forced);
  }
  return refined_top(magnitude, P);
}

/* the modal states c = p b + G . e of modes 0..width-1 (width == M) */
static inline void advance(int64_t width, const linear_system *s, const double e[4], const double *b_re,
                           const double *b_im, double *c_re, double *c_im) {
  const double *gr = s->gain_re, *gi = s->gain_im, *pr = s->pole_re, *pi = s->pole_im;
  int64_t M = s->modes;
  for (int64_t m = 0; m < width; ++m) {
    double kr = gr[m] * e[0] + gr[M + m] * e[1] + gr[2 * M + m] * e[2] + gr[3 * M + m] * e[3];
    double ki = gi[m] * e[0] + gi[M + m] * e[1] + gi[2 * M + m] * e[2] + gi[3 * M + m] * e[3];
    c_re[m] = pr[m] * b_re[m] - pi[m] * b_im[m] + kr;
    c_im[m] = pr[m] * b_im[m] + pi[m] * b_re[m] + ki;
  }
}

typedef struct {  /* a candidate crest at sample k: the states at samples k-1 and k, the inputs at k-1..k+1 */
  int64_t k;
  double magnitude, u[3], du[3];
  double re[2][MAX_MODES], im[2][MAX_MODES];
} candidate;

/* R runs of one system, their grids (R, count) each. Out: peaks (R; +inf where the run left the finite
   numbers), unloaded counts (R). Returns 0, or -1 (no memory, or more modes/sub-points than supported). */
int64_t linear_sweep_speed(const linear_system *s, int64_t runs, int64_t steps, int64_t first,
                           const double *moment, const double *slope, const double *curvature,
                           const double *mean_curvature, double *peaks, int64_t *unloaded) {
  int64_t M = s->modes;
  if (M > MAX_MODES || s->points > 64 || s->points < 3 || first < 0 || first > steps) return -1;
  candidate *kept = malloc(sizeof(candidate) * (size_t)(steps + 1));
  double *U = malloc(sizeof(double) * (size_t)(steps + 2) * 2), *DU = U + steps + 2;
  if (kept == NULL || U == NULL) { free(kept); free(U); return -1; }
  for (int64_t r = 0; r < runs; ++r) {
    const double *f = moment + r * s->count, *df = slope + r * s->count, *d2f = curvature + r * s->count;
    const double *mean = mean_curvature + r * s->count;
    const roll_grid grid = {s->count, s->spacing, s->speed, s->step, s->ramp_in, f, df, d2f};
    int64_t n = 0, wet = 0;
    /* the inputs first, in a loop of their own: their latency (a division, two conversions, the reads) then
       overlaps across samples instead of stalling the recursion */
    for (int64_t k = 0; k <= steps; ++k) {
      int64_t below = roll_input_at(&grid, k, &U[k], &DU[k]);
      wet += mean[below < s->count - 1 ? below : s->count - 1] >= s->unloaded;
    }
    U[steps + 1] = DU[steps + 1] = 0.0;
    /* states at samples k-1 (a), k (b), k+1 (c); |y''| at k-1, k, k+1 (index 0, 1, 2) */
    double state_re[3][MAX_MODES] = {{0}}, state_im[3][MAX_MODES] = {{0}};  /* rotated, never copied */
    double *a_re = state_re[0], *a_im = state_im[0], *b_re = state_re[1], *b_im = state_im[1];
    double *c_re = state_re[2], *c_im = state_im[2];
    double mag[3] = {0.0, fabs(s->feedthrough * U[0]), 0.0};
    double top = 0.0;  /* running max of |y''| over the counted samples so far */
    int finite = 1;
    for (int64_t k = 0; k <= steps; ++k) {
      if (k < steps) {  /* sample k+1 */
        double e[4] = {U[k], U[k + 1], s->step * DU[k], s->step * DU[k + 1]};
        double y = s->feedthrough * U[k + 1];
        if (M == WIDTH) advance(WIDTH, s, e, b_re, b_im, c_re, c_im);  /* a fixed width the compiler vectorises */
        else advance(M, s, e, b_re, b_im, c_re, c_im);
        for (int64_t m = 0; m < M; ++m) y += s->weight_re[m] * c_re[m] - s->weight_im[m] * c_im[m];
        mag[2] = fabs(y);
      }
      if (k >= first) {
        if (!isfinite(mag[1])) finite = 0;
        else if (mag[1] > top) top = mag[1];
        /* a candidate: a sampled local maximum (or the first counted or the last sample) above threshold
           of the running maximum, a superset of those above threshold of the final one */
        int crest = k == first || k == steps || (mag[1] >= mag[0] && mag[1] >= mag[2]);
        if (crest && finite && mag[1] >= s->threshold * top) {
          candidate *c = &kept[n++];
          c->k = k;
          c->magnitude = mag[1];
          for (int j = 0; j < 3; ++j) {
            c->u[j] = k - 1 + j >= 0 ? U[k - 1 + j] : 0.0;
            c->du[j] = k - 1 + j >= 0 ? DU[k - 1 + j] : 0.0;
          }
          memcpy(c->re[0], a_re, sizeof c->re[0]); memcpy(c->im[0], a_im, sizeof c->im[0]);
          memcpy(c->re[1], b_re, sizeof c->re[1]); memcpy(c->im[1], b_im, sizeof c->im[1]);
        }
      }
      double *old_re = a_re, *old_im = a_im;
      a_re = b_re; a_im = b_im; b_re = c_re; b_im = c_im; c_re = old_re; c_im = old_im;
      mag[0] = mag[1]; mag[1] = mag[2];
    }
    unloaded[r] = wet;
    if (!finite) { peaks[r] = INFINITY; continue; }
    double peak = top, bar = s->threshold * top;
    for (int64_t i = 0; i < n; ++i) {  /* the steps beside every candidate above the final bar */
      const candidate *c = &kept[i];
      if (!(c->magnitude >= bar)) continue;
      if (c->k > first) {
        double v = step_peak(s, c->re[0], c->im[0], c->u[0], c->u[1], c->du[0], c->du[1]);
        if (v > peak) peak = v;
      }
      if (c->k < steps) {
        double v = step_peak(s, c->re[1], c->im[1], c->u[1], c->u[2], c->du[1], c->du[2]);
        if (v > peak) peak = v;
      }
    }
    peaks[r] = peak;
  }
  free(kept);
  free(U);
  return 0;
}

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_linear_kernel", "compiled linear sweep", -1, NULL, NULL,
                                    NULL, NULL, NULL};
PyMODINIT_FUNC PyInit__linear_kernel(void) { return PyModule_Create(&module); }
