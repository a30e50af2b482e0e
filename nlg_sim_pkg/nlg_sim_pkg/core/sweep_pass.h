/* What the compiled sweeps (linear_kernel.c, free_play_kernel.c) share, included by both:
 * - the roll excitation of one constant-speed run: u = M(V t_k) and u' = V M'(V t_k) by cubic Hermite
 *   read-back of a RollMomentGrid (track_grid.hermite_basis/hermite_read), faded in by the quintic
 *   smoothstep of sweeps.SettledStart.fade;
 * - the Hermite coefficients of a step's input (lti.hermite_coefficients);
 * - the refined maximum of |y''| on the sub-points of a step (sweeps.refined_peak).
 * Arithmetic in the order of the numpy reference. */
#ifndef NLG_SWEEP_PASS_H
#define NLG_SWEEP_PASS_H
#include <math.h>
#include <stdint.h>

typedef struct {
  int64_t count;                   /* grid points (0: no runway, u = u' = 0) */
  double spacing, speed, step, ramp_in; /* grid spacing [m], V [m/s], h [s], fade-in [s] (0: none) */
  const double *moment, *slope, *curvature; /* M, M', M'' at the grid points */
} roll_grid;

/* u, u' at sample k; returns the grid index below x = V k h (for the Eq. 4 count) */
static inline int64_t roll_input_at(const roll_grid *g, int64_t k, double *u, double *du) {
  if (g->count == 0) {
    *u = *du = 0.0;
    return 0;
  }
  const double *f = g->moment, *df = g->slope, *d2f = g->curvature;
  double t = (double)k * g->step, x = g->speed * t, position = x / g->spacing;
  int64_t below = (int64_t)position, i = below;
  if (i > g->count - 2) i = g->count - 2;
  double a = position - (double)i, a2 = a * a, a3 = a2 * a, h = g->spacing;
  double h00 = 2 * a3 - 3 * a2 + 1, h10 = a3 - 2 * a2 + a, h01 = -2 * a3 + 3 * a2, h11 = a3 - a2;
  double value = h00 * f[i] + h10 * h * df[i] + h01 * f[i + 1] + h11 * h * df[i + 1];
  double rate = g->speed * (h00 * df[i] + h10 * h * d2f[i] + h01 * df[i + 1] + h11 * h * d2f[i + 1]);
  if (g->ramp_in > 0 && t < g->ramp_in) {  /* past the fade-in w = 1, w' = 0: the values themselves */
    double r = t / g->ramp_in;
    r = r < 0 ? 0 : (r > 1 ? 1 : r);
    double w = pow(r, 3.0) * (10 - 15 * r + 6 * r * r), dw = 30 * r * r * ((1 - r) * (1 - r)) / g->ramp_in;
    *u = w * value;
    *du = dw * value + w * rate;
  } else {
    *u = value;
    *du = rate;
  }
  return below;
}

/* lti.hermite_coefficients of one step: u(s) = sum_j a_j (s/h)^j through (u0, u0') and (u1, u1') */
static inline void hermite_step(double u0, double u1, double du0, double du1, double h, double a[4]) {
  double d0 = du0 * h, d1 = du1 * h;
  a[0] = u0;
  a[1] = d0;
  a[2] = 3 * (u1 - u0) - 2 * d0 - d1;
  a[3] = 2 * (u0 - u1) + d0 + d1;
}

/* sweeps.refined_peak of one row: max of magnitude[0..P-1] (P >= 3), raised by a parabola through the
 * top point and its neighbours when the top is inside and the parabola opens downwards */
static inline double refined_top(const double *magnitude, int64_t P) {
  int64_t top = 0;
  for (int64_t p = 1; p < P; ++p)
    if (magnitude[p] > magnitude[top]) top = p;
  int64_t inner = top < 1 ? 1 : (top > P - 2 ? P - 2 : top);
  double left = magnitude[inner - 1], mid = magnitude[inner], right = magnitude[inner + 1];
  double curvature = left - 2 * mid + right;
  if (top == inner && curvature < 0) {
    double refined = mid - (right - left) * (right - left) / (8 * curvature);
    return refined > mid ? refined : mid;
  }
  return magnitude[top];
}
#endif
