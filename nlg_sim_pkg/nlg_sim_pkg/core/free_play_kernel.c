/* Compiled exact piecewise stepping of the free-play model: the loops of piecewise.py's
 * FreePlayStepper (may_leave, resolve, advance) one row at a time, on the stepper's tables.
 *
 * The numpy methods of piecewise.py are the reference; this file evaluates the same formulas per
 * row, with sums in another order and the Gauss-Legendre exponentials by short series (the
 * differences are rounding, tests/unit/test_free_play_kernel.py); see free_play_kernel.py for why
 * it is C and how it is built and loaded.
 *
 * free_play_run: one run of sweeps.free_play_peak_sweep in one pass (the roll input read back and faded
 * in here, sweep_pass.h; the steps; the events; the sample peaks; the refinement of the steps beside the
 * candidate crests; the escape checks, chunk by chunk as the numpy sweep), nothing held per sample.
 * It skips work whose result cannot change the answer, never approximates it: on a region-changing step
 * theta is evaluated exactly only from the first sub-point where its Hermite cubic may leave the region
 * by more than the cubic's error bound, and the y'' sub-grid of a counted segment only where a bound of
 * |y''| on it reaches the running peak (segment_cubic's comment gives the bounds).
 *
 * Layout: every table is C-contiguous as FreePlayStepper holds it; complex tables are
 * double complex (numpy complex128). S speeds, 2 kinds (0 gap, 1 contact), I + 1 sub-points,
 * W modes.
 */
#include <Python.h>
#include <complex.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "sweep_pass.h"

#define GAP 0
#define PLUS 1
#define MINUS 2
#define MAX_WIDTH 16 /* modes per region (the gear has 8 states) */
#define MAX_POINTS 1025 /* sub-points per step, ends included */
#define MAX_CROSSINGS 16 /* as piecewise.py: more means the step is far too large */
/* free_play_run is built twice on x86-64, for AVX2 and for the baseline, and the loader picks the one the CPU
 * runs (an ifunc): the library stays portable and on AVX2 its loops run 4 doubles wide (a sweep 11 % faster).
 * The clones give the same numbers: setup.py compiles with -ffp-contract=off and AVX2 alone has no fused
 * multiply-add; vectorised loops sum in the same order. Every helper is inlined into its caller, so that the
 * clone runs them at its width. */
#if defined(__x86_64__) && defined(__has_attribute)
#if __has_attribute(target_clones)
#define CLONES __attribute__((target_clones("avx2", "default")))
#endif
#endif
#ifndef CLONES
#define CLONES
#endif
#define HOT static inline __attribute__((always_inline))

typedef double complex cplx;

typedef struct {
  int64_t speeds, width, substeps; /* S, W, I */
  int64_t theta, theta_dot;        /* state indices */
  double step, gap, moment;        /* h [s], theta_fp [rad], K_theta theta_fp [N m] */
  const cplx *eigenvalues;         /* (S, 2, W) */
  const cplx *to_state;            /* (S, 2, 8, W) */
  const cplx *to_modal;            /* (S, 2, W, 8) */
  const cplx *input_modal;         /* (S, 2, W) */
  const cplx *force_modal;         /* (S, 2, W) */
  const cplx *acceleration_weights;/* (S, 2, W) */
  const double *input_row;         /* (S,) */
  const double *force_row;         /* (S,) */
  const cplx *decay;               /* (S, 2, I+1, W) */
  const cplx *input_response;      /* (S, 2, I+1, W, 4) */
  const cplx *force_response;      /* (S, 2, I+1, W) */
  const cplx *projected_decay;     /* (S, 2, I+1, 2, W) */
  const double *projected_input;   /* (S, 2, I+1, 2, 4) */
  const double *projected_force;   /* (S, 2, I+1, 2) */
  /* the projected tables with the sub-points last, so a whole segment is one vectorised pass:
   * (theta, y'') at sub-point i = sum_m (re[m][i] Re eta_m + im[m][i] Im eta_m) + input + force */
  const double *scan_decay;        /* (S, 2, 2, 2W, I+1): rows Re(d_m), -Im(d_m) of projected_decay */
  const double *scan_input;        /* (S, 2, 2, 4, I+1) */
  const double *scan_force;        /* (S, 2, 2, I+1) */
  const double *segment_terms;     /* (S, 2, W, 6): |w|, |to_state theta|, |lambda|, |b|, |f|, max(1, e^{Re lambda h}) */
  const cplx *edge_carry;          /* (S, 2, W, 2W): from kind k, sum_{j != theta} to_modal[1 - k][m][j] times
                                      Re to_state[k][j][n] (column n) and -Im to_state[k][j][n] (column W + n) */
} Tables;

static const double GAUSS_NODES[3] = {-0.7745966692414834, 0.0, 0.7745966692414834};
static const double GAUSS_WEIGHTS[3] = {5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0};

HOT int region_of(double theta, double gap) { return theta >= gap ? PLUS : (theta <= -gap ? MINUS : GAP); }
HOT double torque_of(int region, double moment) {
  return region == PLUS ? moment : (region == MINUS ? -moment : 0.0);
}
/* np.maximum: NaN from either side wins */
HOT double np_max(double a, double b) { return (a >= b || isnan(a)) ? a : b; }
HOT double polynomial(const double *a, double r) { return a[0] + r * (a[1] + r * (a[2] + r * a[3])); }
/* complex products by the plain formula, as numpy forms them (no C99 Annex G NaN recovery, which
 * puts a branch in every product and keeps gcc from vectorising) */
HOT cplx cmul(cplx a, cplx b) {
  return CMPLX(creal(a) * creal(b) - cimag(a) * cimag(b), creal(a) * cimag(b) + cimag(a) * creal(b));
}
HOT double real_of_product(cplx a, cplx b) { return creal(a) * creal(b) - cimag(a) * cimag(b); }
HOT int64_t table(int64_t s, int kind) { return s * 2 + kind; } /* (S, 2) index */

/* Full modal state at sub-point `offset` of a segment from eta with input coefficients a. */
HOT void states(const Tables *t, int64_t sk, int64_t offset, const cplx *eta, const double *a, double torque,
                   cplx *out) {
  const int64_t W = t->width, row = sk * (t->substeps + 1) + offset;
  const cplx *decay = t->decay + row * W, *force = t->force_response + row * W;
  const cplx *input = t->input_response + row * W * 4;
  for (int64_t m = 0; m < W; ++m) {
    cplx forced = input[4 * m] * a[0] + input[4 * m + 1] * a[1] + input[4 * m + 2] * a[2] + input[4 * m + 3] * a[3];
    out[m] = cmul(decay[m], eta[m]) + forced + force[m] * torque;
  }
}

/* Row q (0: theta, 1: y'') of the projected values at the sub-points from..to-1 of a segment
 * (piecewise.py projected), out[from..to-1], one vectorised pass per table row. */
HOT void scan(const Tables *t, int64_t sk, int q, int64_t from, int64_t to, const cplx *eta, const double *a,
                 double torque, double *out) {
  const int64_t W = t->width, points = t->substeps + 1;
  const double *decay = t->scan_decay + (sk * 2 + q) * 2 * W * points;
  const double *input = t->scan_input + (sk * 2 + q) * 4 * points, *force = t->scan_force + (sk * 2 + q) * points;
  for (int64_t i = from; i < to; ++i) out[i] = 0.0;
  for (int64_t m = 0; m < W; ++m) {
    const double re = creal(eta[m]), im = cimag(eta[m]), *row_re = decay + 2 * m * points, *row_im = row_re + points;
    for (int64_t i = from; i < to; ++i) out[i] += row_re[i] * re + row_im[i] * im;
  }
  for (int j = 0; j < 4; ++j)
    for (int64_t i = from; i < to; ++i) out[i] += input[j * points + i] * a[j];
  for (int64_t i = from; i < to; ++i) out[i] += force[i] * torque;
}

/* e^{+x} and e^{-x} = e^{+-a} (cos b +- i sin b) for x = a + ib with |a|, |b| <= 1/64 (lambda times a part of a
 * sub-step: |lambda| h / 64 is 0.011 at most for the gear at h = 0.5 ms) by the Taylor series of e^{+-a}, cos b and
 * sin b to degree 8 (truncation below 1e-21: within rounding) instead of two cexp; else by cexp */
HOT void exp_pair(cplx x, cplx *plus, cplx *minus) {
  const double a = creal(x), b = cimag(x);
  if (!(fabs(a) <= 1.0 / 64 && fabs(b) <= 1.0 / 64)) {
    *plus = cexp(x);
    *minus = cexp(-x);
    return;
  }
  const double a2 = a * a, b2 = b * b;
  const double even = 1 + a2 * (1.0 / 2 + a2 * (1.0 / 24 + a2 * (1.0 / 720 + a2 * (1.0 / 40320))));
  const double odd = a * (1 + a2 * (1.0 / 6 + a2 * (1.0 / 120 + a2 * (1.0 / 5040))));
  const double cosine = 1 - b2 * (1.0 / 2 - b2 * (1.0 / 24 - b2 * (1.0 / 720 - b2 * (1.0 / 40320))));
  const double sine = b * (1 - b2 * (1.0 / 6 - b2 * (1.0 / 120 - b2 * (1.0 / 5040))));
  const double up = even + odd, down = even - odd;
  *plus = CMPLX(up * cosine, up * sine);
  *minus = CMPLX(down * cosine, -down * sine);
}

/* piecewise.shifted_coefficients: a'_k = sum_j a_j C(j, k) start^(j - k), summed in its order */
HOT void shift_coefficients(double *a, double start) {
  const double p1 = start, p2 = start * start, p3 = start * start * start;
  const double out[4] = {a[0] + a[1] * p1 + a[2] * p2 + a[3] * p3, a[1] + a[2] * 2 * p1 + a[3] * 3 * p2,
                         a[2] + a[3] * 3 * p1, a[3]};
  memcpy(a, out, sizeof out);
}

/* s in [0, 1] where the Hermite cubic through (p0, m0), (p1, m1) meets edge (piecewise.py _cubic_root). */
HOT double cubic_root(double p0, double m0, double p1, double m1, double edge) {
  double c0 = p0 - edge, c1 = m0, c2 = 3 * (p1 - p0) - 2 * m0 - m1, c3 = 2 * (p0 - p1) + m0 + m1;
  double s = p1 != p0 ? (edge - p0) / (p1 - p0) : 0.5;
  s = s < 0.0 ? 0.0 : (s > 1.0 ? 1.0 : s);
  for (int i = 0; i < 3; ++i) {
    double slope = (3 * c3 * s + 2 * c2) * s + c1;
    if (slope != 0) s -= (((c3 * s + c2) * s + c1) * s + c0) / slope;
    s = s < 0.0 ? 0.0 : (s > 1.0 ? 1.0 : s);
  }
  return s;
}

/* piecewise.py may_leave for one row: theta (p0, d0) at the step start, (p1, d1) at its end. */
HOT int may_leave_row(const Tables *t, int region, double p0, double d0, double p1, double d1) {
  double m0 = d0 * t->step, m1 = d1 * t->step;
  double c1 = m0, c2 = 3 * (p1 - p0) - 2 * m0 - m1, c3 = 2 * (p0 - p1) + m0 + m1;
  /* the cubic lies in the hull of its Bernstein control points p0, p0 + m0/3, p1 - m1/3, p1, and a region is an
   * interval: all four inside, so is every extremum (the test below then says 0 too, but costs a square root);
   * tested without branches (a NaN is inside no region: the test below then decides) */
  const double q0 = p0, q1 = p0 + m0 / 3, q2 = p1 - m1 / 3, q3 = p1, g = t->gap;
  const int hull_inside = region == GAP ? (fabs(q0) < g) & (fabs(q1) < g) & (fabs(q2) < g) & (fabs(q3) < g)
                          : region == PLUS ? (q0 >= g) & (q1 >= g) & (q2 >= g) & (q3 >= g)
                                           : (q0 <= -g) & (q1 <= -g) & (q2 <= -g) & (q3 <= -g);
  if (hull_inside) return 0;
  if (region_of(p1, t->gap) != region) return 1;
  double discriminant = c2 * c2 - 3 * c1 * c3;
  double root = sqrt(discriminant > 0.0 ? discriminant : 0.0);
  for (int i = 0; i < 2; ++i) {
    double sign = i == 0 ? 1.0 : -1.0;
    double s = c3 != 0 ? (-c2 + sign * root) / (3 * c3) : (c2 != 0 ? -c1 / (2 * c2) : 0.0);
    if (!(s > 0 && s < 1)) s = 0.0;
    if (region_of(p0 + s * (c1 + s * (c2 + s * c3)), t->gap) != region) return 1;
  }
  return 0;
}

/* the first k in from..to-1 with theta[k] outside `region`, or -1: the test of every point first (a loop
 * gcc vectorises), the search only in a block that leaves */
HOT int64_t first_outside(const double *theta, int64_t from, int64_t to, int region, double gap) {
  int any = 0;
  if (region == GAP)
    for (int64_t k = from; k < to; ++k) any |= fabs(theta[k]) >= gap;
  else if (region == PLUS)
    for (int64_t k = from; k < to; ++k) any |= theta[k] < gap || isnan(theta[k]);
  else
    for (int64_t k = from; k < to; ++k) any |= theta[k] > -gap || isnan(theta[k]);
  if (!any) return -1;
  for (int64_t k = from; k < to; ++k)
    if (region_of(theta[k], gap) != region) return k;
  return -1;
}

/* max |v[k]|, k < n, NaN if any is (np.max) */
HOT double largest_magnitude(const double *v, int64_t n) {
  double top = 0.0;
  int nan = 0;
  for (int64_t k = 0; k < n; ++k) {
    double x = fabs(v[k]);
    top = x > top ? x : top;
    nan |= x != x;
  }
  return nan ? NAN : top;
}

/* theta evaluated exactly in blocks from the first sub-point that may leave, with the sub-point before it (the root's
 * other end when the exit is the block's first: 86 % of the Fig. 16 sweep's crossings, the next 13 %): 4 points, one
 * pass (one AVX2 vector) */
#define EXACT_BLOCK 4

/* segment_cubic: a quantity v = Re sum_m row_m eta_m + direct_u u + direct_torque torque (theta, y'') on a
 * segment of L [s] in kind sk from modal state eta0 to eta1 (its own trajectory's state at the segment's end), input
 * u = sum_j a_j (sigma / h)^j from the segment start: the Hermite cubic through v and its rate at both ends
 * (p0, p1; m0, m1 the rates times L) and a bound `error` of |v - cubic| on the segment: the cubic's error
 * L^4/384 max|v''''|, where with eta' = lambda eta + g, g = b u + f torque (u'''' = 0),
 * v'''' = Re sum_m row_m (lambda^4 eta + lambda^3 g + lambda^2 g' + lambda g'' + g'''), bounded with
 * |eta(sigma)| <= max(1, e^{Re lambda h}) (|eta0| + L max|g|) and the bounds of u and its derivatives from |a_j|
 * (Tables.segment_terms, its column `magnitude`: |row_m|), plus far more than the rounding of the sums.
 * A rigorous bound, not an estimate: a sub-point is skipped only if its exact value cannot decide. */
typedef struct {
  double p0, m0, p1, m1, error;
} segment_cubic;

/* The sums of a segment's error bounds (see above) for y'' (index 0, row w) and theta (1, its to_state row), in
 * one pass over the modes: the bound of the fourth derivative and the size of the terms (for the rounding) */
typedef struct {
  double fourth[2], size[2], U0, L;
} segment_bounds;

HOT void segment_bounds_of(const Tables *t, int64_t sk, const cplx *eta0, const double *a, double torque, double L,
                           segment_bounds *out) {
  const int64_t W = t->width;
  const double h = t->step, a1 = fabs(a[1]), a2 = fabs(a[2]), a3 = fabs(a[3]);
  const double U0 = fabs(a[0]) + a1 + a2 + a3, U1 = (a1 + 2 * a2 + 3 * a3) / h, U2 = (2 * a2 + 6 * a3) / (h * h);
  const double U3 = 6 * a3 / (h * h * h);
  const double *terms = t->segment_terms + sk * W * 6;
  double fourth[2] = {0.0, 0.0}, size[2] = {0.0, 0.0};
  for (int64_t m = 0; m < W; ++m) { /* columns: |w|, |theta row|, |lambda|, |b|, |f|, max(1, e^{Re lambda h}) */
    const double *q = terms + 6 * m, l = q[2], l2 = l * l, forcing = q[3] * U0 + q[4] * fabs(torque);
    const double state = q[5] * (fabs(creal(eta0[m])) + fabs(cimag(eta0[m])) + L * forcing);
    const double derivative = l2 * l2 * state + l2 * l * forcing + l2 * q[3] * U1 + l * q[3] * U2 + q[3] * U3;
    for (int k = 0; k < 2; ++k) fourth[k] += q[k] * derivative, size[k] += q[k] * state;
  }
  for (int k = 0; k < 2; ++k) out->fourth[k] = fourth[k], out->size[k] = size[k];
  out->U0 = U0, out->L = L;
}

/* The bound `error` of a segment_cubic whose ends (p0, m0, p1, m1) are set, of quantity `index` of b */
HOT void bound_error(const segment_bounds *b, int index, double direct_u, double direct_torque, double torque,
                     segment_cubic *c) {
  const double L2 = b->L * b->L, size = b->size[index] + fabs(direct_u) * b->U0 + fabs(direct_torque * torque);
  c->error = L2 * L2 / 384 * b->fourth[index] * (1 + 1e-9)
             + 1e-12 * (size + fabs(c->p0) + fabs(c->p1) + fabs(c->m0) + fabs(c->m1));
}

/* The cubic of y'' on a segment: its rate y''' = Re sum_m w_m (lambda eta + b u + f torque) + d u' */
HOT segment_cubic y_cubic(const Tables *t, int64_t s, int64_t sk, const cplx *eta0, const cplx *eta1,
                          const double *a, double torque, const segment_bounds *bounds) {
  const int64_t W = t->width;
  const double L = bounds->L, h = t->step, r = L / h, d = t->input_row[s], e = t->force_row[s];
  const cplx *lam = t->eigenvalues + sk * W, *b = t->input_modal + sk * W, *f = t->force_modal + sk * W;
  const cplx *w = t->acceleration_weights + sk * W;
  const double u0 = a[0], u1 = polynomial(a, r), du0 = a[1] / h, du1 = (a[1] + r * (2 * a[2] + 3 * a[3] * r)) / h;
  double v0 = d * u0 + e * torque, v1 = d * u1 + e * torque, dv0 = d * du0, dv1 = d * du1;
  for (int64_t m = 0; m < W; ++m) {
    v0 += real_of_product(w[m], eta0[m]);
    v1 += real_of_product(w[m], eta1[m]);
    dv0 += real_of_product(w[m], cmul(lam[m], eta0[m]) + b[m] * u0 + f[m] * torque);
    dv1 += real_of_product(w[m], cmul(lam[m], eta1[m]) + b[m] * u1 + f[m] * torque);
  }
  segment_cubic c = {v0, dv0 * L, v1, dv1 * L, 0.0};
  bound_error(bounds, 0, d, e, torque, &c);
  return c;
}

/* The cubic of theta on a segment: its rate is theta' (the state, to_state's theta' row); angles: (theta,
 * theta') at both ends if known (the full step's), else NULL */
HOT segment_cubic theta_cubic(const Tables *t, int64_t sk, const double *angles, const cplx *eta0,
                              const cplx *eta1, double torque, const segment_bounds *bounds) {
  const int64_t W = t->width;
  const double L = bounds->L;
  segment_cubic c;
  if (angles != NULL) {
    c.p0 = angles[0], c.m0 = angles[1] * L, c.p1 = angles[2], c.m1 = angles[3] * L;
  } else {
    const cplx *row = t->to_state + (sk * 8 + t->theta) * W, *rate = t->to_state + (sk * 8 + t->theta_dot) * W;
    double v0 = 0.0, v1 = 0.0, dv0 = 0.0, dv1 = 0.0;
    for (int64_t m = 0; m < W; ++m) {
      v0 += real_of_product(row[m], eta0[m]);
      v1 += real_of_product(row[m], eta1[m]);
      dv0 += real_of_product(rate[m], eta0[m]);
      dv1 += real_of_product(rate[m], eta1[m]);
    }
    c.p0 = v0, c.m0 = dv0 * L, c.p1 = v1, c.m1 = dv1 * L;
  }
  bound_error(bounds, 1, 0.0, 0.0, torque, &c);
  return c;
}

/* An upper bound of |y''| on a segment (y_cubic): the cubic lies within the hull of its Bernstein control points */
HOT double segment_y_bound(const Tables *t, int64_t s, int64_t sk, const cplx *eta0, const cplx *eta1,
                           const double *a, double torque, const segment_bounds *bounds) {
  const segment_cubic c = y_cubic(t, s, sk, eta0, eta1, a, torque, bounds);
  double hull = fmax(fmax(fabs(c.p0), fabs(c.p0 + c.m0 / 3)), fmax(fabs(c.p1 - c.m1 / 3), fabs(c.p1)));
  return (hull + c.error) * (1 + 1e-9);
}

/* A cruder upper bound of |y''| on a segment, from the magnitudes alone (segment_cubic's comment):
 * |y''| <= sum_m |w_m| max|eta_m| + |d| max|u| + |e torque| (bounds->size[0]: the modal sum) */
HOT double segment_y_magnitude_bound(const Tables *t, int64_t s, double torque, const segment_bounds *bounds) {
  return (bounds->size[0] + fabs(t->input_row[s]) * bounds->U0 + fabs(t->force_row[s] * torque)) * (1 + 1e-9);
}

/* 1 if v is inside `region` by more than margin (so the exact value the cubic stands for is inside) */
HOT int surely_inside(double v, int region, double gap, double margin) {
  return region == GAP ? (v < gap - margin && v > -gap + margin)
                       : (region == PLUS ? v >= gap + margin : v <= -gap - margin);
}

/* the cubic p0 + x (c1 + x (c2 + x c3)) at sub-point k (x = k inverse) */
HOT double cubic_at(int64_t k, double inverse, double p0, double c1, double c2, double c3) {
  const double x = k * inverse;
  return p0 + x * (c1 + x * (c2 + x * c3));
}

/* 1 if the cubic is surely inside `region` at sub-point k */
HOT int inside_at(int64_t k, double inverse, double p0, double c1, double c2, double c3, int region, double gap,
                  double margin) {
  return surely_inside(cubic_at(k, inverse, p0, c1, c2, c3), region, gap, margin);
}

/* The first sub-point k in from..last (of `last` sub-intervals on the segment) where theta may be outside
 * `region`: where its cubic c is not surely inside (by c.error); last + 1 if none. First the hull of the cubic
 * on [from/last, 1] (its Bernstein control points, O(1)); else, on each piece where the cubic is monotone
 * (split at the roots of its derivative), the sub-points surely inside form one run from the piece's start
 * (the inside of a region is an interval), so its first one outside is found by bisection. */
HOT int64_t first_possible_exit(const segment_cubic *c, int64_t from, int64_t last, int region, double gap) {
  const double p0 = c->p0, c1 = c->m0, c2 = 3 * (c->p1 - c->p0) - 2 * c->m0 - c->m1;
  const double c3 = 2 * (c->p0 - c->p1) + c->m0 + c->m1, margin = c->error, inverse = 1.0 / (double)last;
  const double s = from * inverse, w = 1.0 - s; /* the cubic on [s, 1] in t = (s' - s) / w */
  const double d0 = p0 + s * (c1 + s * (c2 + s * c3)), d1 = w * (c1 + s * (2 * c2 + 3 * c3 * s));
  const double d2 = w * w * (c2 + 3 * c3 * s), d3 = w * w * w * c3;
  if (surely_inside(d0, region, gap, margin) && surely_inside(d0 + d1 / 3, region, gap, margin)
      && surely_inside(d0 + (2 * d1 + d2) / 3, region, gap, margin)
      && surely_inside(d0 + d1 + d2 + d3, region, gap, margin))
    return last + 1;
  /* the last sub-point of each monotone piece: the sub-points up to each root of 3 c3 x^2 + 2 c2 x + c1 */
  int64_t ends[3], pieces = 0;
  double roots[2];
  int count = 0;
  if (c3 != 0) {
    const double discriminant = c2 * c2 - 3 * c3 * c1;
    if (discriminant > 0) {
      const double root = sqrt(discriminant), x0 = (-c2 - root) / (3 * c3), x1 = (-c2 + root) / (3 * c3);
      roots[0] = x0 < x1 ? x0 : x1, roots[1] = x0 < x1 ? x1 : x0, count = 2;
    }
  } else if (c2 != 0) {
    roots[0] = -c1 / (2 * c2), count = 1;
  }
  for (int i = 0; i < count; ++i)
    if (roots[i] > s && roots[i] < 1) ends[pieces++] = (int64_t)(roots[i] * last);
  ends[pieces++] = last;
  int64_t begin = from;
  for (int i = 0; i < pieces; ++i) {
    int64_t end = ends[i] < last ? ends[i] : last;
    if (end < begin) continue;
    const double first = cubic_at(begin, inverse, p0, c1, c2, c3), final = cubic_at(end, inverse, p0, c1, c2, c3);
    if (!surely_inside(first, region, gap, margin)) return begin;
    if (!surely_inside(final, region, gap, margin)) {
      int64_t inside = begin, outside = end; /* bisection: inside at `inside`, outside at `outside` */
      /* first the two sub-points around where the chord from `first` to `final` meets the margin's edge: on a
       * sub-grid the cubic is close to its chord, so these two are mostly the answer (a bisection's coin tosses
       * cost more than the work); any probe keeps the bracket, so the bisection ends at the same sub-point */
      const double edge = region == GAP ? (final > 0 ? gap - margin : margin - gap)
                          : (region == PLUS ? gap + margin : -gap - margin);
      const double guess = begin + (edge - first) / (final - first) * (double)(end - begin);
      if (guess > begin && guess < end) { /* not NaN */
        const int64_t k = (int64_t)ceil(guess);
        for (int64_t probe = k - 1; probe <= k; ++probe)
          if (probe > inside && probe < outside) {
            if (inside_at(probe, inverse, p0, c1, c2, c3, region, gap, margin)) inside = probe;
            else outside = probe;
          }
      }
      while (outside - inside > 1) {
        const int64_t middle = inside + (outside - inside) / 2;
        if (inside_at(middle, inverse, p0, c1, c2, c3, region, gap, margin)) inside = middle;
        else outside = middle;
      }
      return outside;
    }
    begin = end + 1;
  }
  return last + 1;
}


/* piecewise.py resolve for one row: exact end state, region and max |y''| of a step that may
 * change region. plain_end: the state at the step end if it stays in `region` (the full step of its
 * tables), plain_angles: (theta, theta') at the step's start and plain end, or NULL (then computed). The max |y''| (peak_out) only if `counted`; on the sub-points of a segment only if its
 * bound (segment_y_bound) reaches `bar` (-INFINITY: always): below bar they cannot raise a peak >= bar.
 * Returns 0, or -1 after MAX_CROSSINGS crossings within the step. */
HOT int resolve_row(const Tables *t, int64_t s, int region, const cplx *eta_start, const double *coefficients,
                       const cplx *plain_end, const double *plain_angles, int counted, double bar, cplx *eta_end,
                       int *region_end, double *peak_out) {
  const int64_t W = t->width, count = t->substeps;
  const double delta = 1.0 / (double)count, span = t->step * delta;
  cplx eta[MAX_WIDTH], ends[2][MAX_WIDTH], slopes[2][MAX_WIDTH], at_edge[MAX_WIDTH];
  double shifted[4], peak = 0.0;
  int64_t start = 0;
  memcpy(eta, eta_start, W * sizeof(cplx));
  memcpy(shifted, coefficients, sizeof shifted);
  for (int crossing = 0; crossing < MAX_CROSSINGS; ++crossing) {
    const int kind = region != GAP;
    const int64_t sk = table(s, kind), last = count - start;
    const double torque = torque_of(region, t->moment);
    double theta_before = 0.0, theta_after = 0.0, thetas[MAX_POINTS], ys[MAX_POINTS];
    /* the state at the step end in this region (the segment's own trajectory) */
    const cplx *segment_end = start == 0 && plain_end != NULL ? plain_end : eta_end;
    if (segment_end == eta_end) states(t, sk, last, eta, shifted, torque, eta_end);
    /* theta on the sub-points 1..last: exactly only from the first where its cubic may leave the region, in
     * blocks, on to the first exit (the others are inside: first_possible_exit) */
    segment_bounds bounds;
    segment_bounds_of(t, sk, eta, shifted, torque, last * span, &bounds);
    const segment_cubic theta = theta_cubic(t, sk, start == 0 ? plain_angles : NULL, eta, segment_end, torque,
                                            &bounds);
    int64_t exit = -1;
    for (int64_t from = 1; from <= last && exit < 0;) {
      from = first_possible_exit(&theta, from, last, region, t->gap);
      if (from > last) break;
      const int64_t to = from + EXACT_BLOCK < last + 1 ? from + EXACT_BLOCK : last + 1;
      scan(t, sk, 0, from, to, eta, shifted, torque, thetas);
      exit = first_outside(thetas, from, to, region, t->gap);
      if (exit == from) scan(t, sk, 0, from - 1, from, eta, shifted, torque, thetas); /* theta before the exit */
      from = to;
    }
    const int64_t inside = exit < 0 ? last + 1 : exit; /* the sub-points before the exit */
    int below = 0; /* |y''| on the segment surely below bar (then also at its crossing) */
    if (counted) {
      if (bar > 0 && isfinite(bar)) /* the bound by magnitudes first (no cubic: half the sweep's segments), then the cubic's */
        below = segment_y_magnitude_bound(t, s, torque, &bounds) < bar
                || segment_y_bound(t, s, sk, eta, segment_end, shifted, torque, &bounds) < bar;
      if (!below) {
        scan(t, sk, 1, 0, inside, eta, shifted, torque, ys); /* y'' only where it counts */
        peak = np_max(peak, largest_magnitude(ys, inside));
      }
    }
    if (exit > 0) theta_before = thetas[exit - 1], theta_after = thetas[exit];
    if (exit < 0) { /* no crossing left: the state at the step end */
      if (segment_end != eta_end) memcpy(eta_end, segment_end, W * sizeof(cplx));
      *region_end = region;
      *peak_out = peak;
      return 0;
    }
    const cplx *lam = t->eigenvalues + sk * W, *b = t->input_modal + sk * W, *f = t->force_modal + sk * W;
    const cplx *theta_row = t->to_state + (sk * 8 + t->theta) * W;
    double rates[2];
    for (int e = 0; e < 2; ++e) {
      int64_t offset = exit - 1 + e;
      double u = polynomial(shifted, offset * delta);
      states(t, sk, offset, eta, shifted, torque, ends[e]);
      rates[e] = 0.0;
      for (int64_t m = 0; m < W; ++m) {
        slopes[e][m] = (cmul(lam[m], ends[e][m]) + b[m] * u + f[m] * torque) * span;
        rates[e] += real_of_product(slopes[e][m], theta_row[m]);
      }
    }
    double edge = region == GAP ? (theta_after > 0 ? t->gap : -t->gap) : (region == PLUS ? t->gap : -t->gap);
    double frac = cubic_root(theta_before, rates[0], theta_after, rates[1], edge);
    double f2 = frac * frac, f3 = frac * frac * frac;
    double h00 = 2 * f3 - 3 * f2 + 1, h10 = f3 - 2 * f2 + frac, h01 = -2 * f3 + 3 * f2, h11 = f3 - f2;
    for (int64_t m = 0; m < W; ++m)
      at_edge[m] = h00 * ends[0][m] + h10 * slopes[0][m] + h01 * ends[1][m] + h11 * slopes[1][m];
    double local = (double)(exit - 1) + frac; /* the crossing, in sub-intervals from the segment start */
    if (counted && !below) { /* below bar: the crossing lies on the segment's trajectory, within its bound */
      double u_edge = polynomial(shifted, local * delta);
      const cplx *weights = t->acceleration_weights + sk * W;
      double y_edge = 0.0;
      for (int64_t m = 0; m < W; ++m) y_edge += real_of_product(at_edge[m], weights[m]);
      y_edge += t->input_row[s] * u_edge + t->force_row[s] * torque;
      peak = np_max(peak, fabs(y_edge)); /* y'' is continuous across the edge */
    }
    double edge_re[MAX_WIDTH], edge_im[MAX_WIDTH];
    for (int64_t m = 0; m < W; ++m) edge_re[m] = creal(at_edge[m]), edge_im[m] = cimag(at_edge[m]);
    const int new_region = region == GAP ? (edge > 0 ? PLUS : MINUS) : GAP;
    const int64_t nk = table(s, new_region != GAP);
    const double new_torque = torque_of(new_region, t->moment);
    const cplx *lam_new = t->eigenvalues + nk * W, *b_new = t->input_modal + nk * W, *f_new = t->force_modal + nk * W;
    /* carry the new region's state from the crossing to sub-point `exit` (3-point Gauss-Legendre) */
    double length = (1.0 - frac) * span, u_nodes[3];
    for (int q = 0; q < 3; ++q) u_nodes[q] = polynomial(shifted, (local + (1.0 - frac) * (1.0 + GAUSS_NODES[q]) / 2.0) * delta);
    for (int64_t m = 0; m < W; ++m) {
      /* the new region's modal state of the state at the edge with theta set to the edge: to_modal (new) times
       * to_state (old) with theta's column and row apart, one product (Tables.edge_carry) */
      const cplx *carry = t->edge_carry + (sk * W + m) * 2 * W;
      cplx carried = 0.0, integral = 0.0;
      /* the lags are length (1 - g_q) / 2: e^{lam lag} from e^{lam length / 2} and e^{+-lam length sqrt(0.6) / 2}
       * (equal to rounding) */
      cplx half, unused, spread, narrow;
      exp_pair(lam_new[m] * (0.5 * length), &half, &unused);
      exp_pair(lam_new[m] * (0.5 * length * GAUSS_NODES[2]), &spread, &narrow);
      const cplx decays[3] = {cmul(half, spread), half, cmul(half, narrow)};
      for (int64_t n = 0; n < W; ++n) carried += carry[n] * edge_re[n] + carry[W + n] * edge_im[n];
      carried += t->to_modal[(nk * W + m) * 8 + t->theta] * edge;
      for (int q = 0; q < 3; ++q)
        integral += GAUSS_WEIGHTS[q] * cmul(decays[q], b_new[m] * u_nodes[q] + f_new[m] * new_torque);
      eta[m] = cmul(cmul(half, half), carried) + 0.5 * length * integral;
    }
    region = new_region;
    start += exit;
    shift_coefficients(shifted, exit * delta);
  }
  return -1;
}

/* ---- entry points (ctypes) ------------------------------------------------------------- */

/* may_leave for n rows: start, end (n, 2) of (theta, theta'); out (n,) 0/1. */
void free_play_may_leave(const Tables *t, int64_t n, const int64_t *region, const double *start, const double *end,
                         uint8_t *out) {
  for (int64_t i = 0; i < n; ++i)
    out[i] = (uint8_t)may_leave_row(t, (int)region[i], start[2 * i], start[2 * i + 1], end[2 * i], end[2 * i + 1]);
}

/* resolve for n rows: speed index (n,), region (n,) in/out, eta (n, W) in/out, a (n, 4), peak (n,) out.
 * Returns 0, or 1 + the row that crossed more than MAX_CROSSINGS times. */
int64_t free_play_resolve(const Tables *t, int64_t n, const int64_t *speed, int64_t *region, cplx *eta,
                          const double *a, double *peak) {
  const int64_t W = t->width;
  cplx out[MAX_WIDTH];
  for (int64_t i = 0; i < n; ++i) {
    int end_region;
    if (resolve_row(t, speed[i], (int)region[i], eta + i * W, a + 4 * i, NULL, NULL, 1, -INFINITY, out, &end_region,
                    peak + i))
      return 1 + i;
    memcpy(eta + i * W, out, W * sizeof(cplx));
    region[i] = end_region;
  }
  return 0;
}

/* `steps` steps of n rows (the loop of sweeps.free_play_peak_sweep): eta (n, W), region (n,), previous
 * (n, 2) (theta, theta') in/out at the chunk start/end; coefficients (n, 4, steps); u (n, steps + 1);
 * peak (n,) in/out, raised by the in-step maxima of region-changing steps k >= counted_from;
 * history (n, W, steps + 1), regions (n, steps + 1), event (n, steps), acceleration (n, steps + 1) out.
 * Returns 0, or 1 + the row that crossed more than MAX_CROSSINGS times in one step. */
int64_t free_play_advance(const Tables *t, int64_t n, int64_t steps, const int64_t *speed, cplx *eta,
                          int64_t *region, double *previous, const double *coefficients, const double *u,
                          int64_t counted_from, double *peak, cplx *history, int8_t *regions, uint8_t *event,
                          double *acceleration) {
  const int64_t W = t->width, last = t->substeps;
  for (int64_t i = 0; i < n; ++i) {
    const int64_t s = speed[i];
    cplx state[MAX_WIDTH], next[MAX_WIDTH];
    int reg = (int)region[i];
    double theta = previous[2 * i], rate = previous[2 * i + 1], top = peak[i];
    const double *a_row = coefficients + i * 4 * steps, *u_row = u + i * (steps + 1);
    cplx *h_row = history + i * W * (steps + 1);
    memcpy(state, eta + i * W, W * sizeof(cplx));
    for (int64_t k = 0; k <= steps; ++k) {
      const int64_t sk = table(s, reg != GAP);
      const double torque = torque_of(reg, t->moment);
      if (k > 0) {
        const double a[4] = {a_row[k - 1], a_row[steps + k - 1], a_row[2 * steps + k - 1], a_row[3 * steps + k - 1]};
        const cplx *pole = t->decay + (sk * (last + 1) + last) * W;
        const cplx *gains = t->input_response + (sk * (last + 1) + last) * W * 4;
        const cplx *force = t->force_response + (sk * (last + 1) + last) * W;
        const cplx *theta_row = t->to_state + (sk * 8 + t->theta) * W, *rate_row = t->to_state + (sk * 8 + t->theta_dot) * W;
        double new_theta = 0.0, new_rate = 0.0;
        for (int64_t m = 0; m < W; ++m) {
          cplx forced = gains[4 * m] * a[0] + gains[4 * m + 1] * a[1] + gains[4 * m + 2] * a[2] + gains[4 * m + 3] * a[3];
          next[m] = cmul(pole[m], state[m]) + forced + force[m] * torque;
          new_theta += real_of_product(theta_row[m], next[m]);
          new_rate += real_of_product(rate_row[m], next[m]);
        }
        event[i * steps + k - 1] = 0;
        if (may_leave_row(t, reg, theta, rate, new_theta, new_rate)) {
          double inside;
          int end_region;
          if (resolve_row(t, s, reg, state, a, NULL, NULL, 1, -INFINITY, next, &end_region, &inside)) return 1 + i;
          reg = end_region;
          const int64_t nk = table(s, reg != GAP);
          theta_row = t->to_state + (nk * 8 + t->theta) * W;
          rate_row = t->to_state + (nk * 8 + t->theta_dot) * W;
          new_theta = new_rate = 0.0;
          for (int64_t m = 0; m < W; ++m) {
            new_theta += real_of_product(theta_row[m], next[m]);
            new_rate += real_of_product(rate_row[m], next[m]);
          }
          event[i * steps + k - 1] = 1;
          if (k - 1 >= counted_from) top = np_max(top, inside);
        }
        memcpy(state, next, W * sizeof(cplx));
        theta = new_theta;
        rate = new_rate;
      }
      const int64_t now = table(s, reg != GAP);
      const cplx *weights = t->acceleration_weights + now * W;
      double y = 0.0;
      for (int64_t m = 0; m < W; ++m) {
        h_row[m * (steps + 1) + k] = state[m];
        y += real_of_product(weights[m], state[m]);
      }
      regions[i * (steps + 1) + k] = (int8_t)reg;
      acceleration[i * (steps + 1) + k] = y + t->input_row[s] * u_row[k] + t->force_row[s] * torque_of(reg, t->moment);
    }
    memcpy(eta + i * W, state, W * sizeof(cplx));
    region[i] = reg;
    previous[2 * i] = theta;
    previous[2 * i + 1] = rate;
    peak[i] = top;
  }
  return 0;
}

/* ---- one run of a sweep in one pass (sweeps.free_play_peak_sweep) ----------------------------- */

#define STEP_WIDTH 6 /* W <= STEP_WIDTH is stepped at this fixed width (zero-padded), which gcc vectorises */

typedef struct { /* the full-step tables of one speed and kind, split into real and imaginary parts */
  double pole_re[MAX_WIDTH], pole_im[MAX_WIDTH], gain_re[4][MAX_WIDTH], gain_im[4][MAX_WIDTH];
  double force_re[MAX_WIDTH], force_im[MAX_WIDTH], theta_re[MAX_WIDTH], theta_im[MAX_WIDTH];
  double rate_re[MAX_WIDTH], rate_im[MAX_WIDTH], weight_re[MAX_WIDTH], weight_im[MAX_WIDTH];
} step_table;

typedef struct {
  int64_t steps, chunk, counted_from; /* steps of the run; the reference's chunk (its escape checks and crest
                                         windows); the first counted sample (and step) */
  double threshold;                   /* refined: steps beside sampled crests above threshold x the peak */
  int64_t bounded[5];                 /* the run escapes when a state z[bounded[i]] leaves [-bounds[i], bounds[i]] */
  double bounds[5];                   /* or any state is not finite (simulation.STATE_BOUNDS) */
} run_settings;

typedef struct { /* a step to refine (sweeps._refine_free_play): its start state, region and input, the crest's |y''| */
  cplx eta[MAX_WIDTH];
  double a[4], magnitude;
  int region;
} interval;

HOT void split(const cplx *z, int64_t W, double *re, double *im) {
  for (int64_t m = 0; m < W; ++m) re[m] = creal(z[m]), im[m] = cimag(z[m]);
}

HOT void fill_step_table(const Tables *t, int64_t sk, step_table *out) {
  const int64_t W = t->width, last = t->substeps, row = sk * (last + 1) + last;
  memset(out, 0, sizeof *out);
  split(t->decay + row * W, W, out->pole_re, out->pole_im);
  split(t->force_response + row * W, W, out->force_re, out->force_im);
  for (int64_t m = 0; m < W; ++m)
    for (int j = 0; j < 4; ++j) {
      cplx g = t->input_response[(row * W + m) * 4 + j];
      out->gain_re[j][m] = creal(g), out->gain_im[j][m] = cimag(g);
    }
  split(t->to_state + (sk * 8 + t->theta) * W, W, out->theta_re, out->theta_im);
  split(t->to_state + (sk * 8 + t->theta_dot) * W, W, out->rate_re, out->rate_im);
  split(t->acceleration_weights + sk * W, W, out->weight_re, out->weight_im);
}

/* the plain step of modes 0..width-1: next = pole state + gains . a + force torque (as free_play_advance),
 * and theta, theta' and Re(w . next) (y'' without its direct terms) at its end */
HOT void plain_step(int64_t width, const step_table *k, const double *a, double torque, const double *sr,
                              const double *si, double *nr, double *ni, double *out) {
  double th = 0.0, ra = 0.0, y = 0.0;
  for (int64_t m = 0; m < width; ++m) {
    double fr = k->gain_re[0][m] * a[0] + k->gain_re[1][m] * a[1] + k->gain_re[2][m] * a[2] + k->gain_re[3][m] * a[3];
    double fi = k->gain_im[0][m] * a[0] + k->gain_im[1][m] * a[1] + k->gain_im[2][m] * a[2] + k->gain_im[3][m] * a[3];
    nr[m] = (k->pole_re[m] * sr[m] - k->pole_im[m] * si[m]) + fr + k->force_re[m] * torque;
    ni[m] = (k->pole_re[m] * si[m] + k->pole_im[m] * sr[m]) + fi + k->force_im[m] * torque;
  }
  for (int64_t m = 0; m < width; ++m) {
    th += k->theta_re[m] * nr[m] - k->theta_im[m] * ni[m];
    ra += k->rate_re[m] * nr[m] - k->rate_im[m] * ni[m];
    y += k->weight_re[m] * nr[m] - k->weight_im[m] * ni[m];
  }
  out[0] = th, out[1] = ra, out[2] = y;
}

HOT double projection(const double *row_re, const double *row_im, const double *re, const double *im, int64_t W) {
  double sum = 0.0;
  for (int64_t m = 0; m < W; ++m) sum += row_re[m] * re[m] - row_im[m] * im[m];
  return sum;
}

/* 1 if the state (re, im) in kind sk has left the model's domain */
HOT int escaped(const Tables *t, const run_settings *c, int64_t sk, const double *re, const double *im) {
  const int64_t W = t->width;
  double z[8];
  for (int j = 0; j < 8; ++j) {
    const cplx *row = t->to_state + (sk * 8 + j) * W;
    z[j] = 0.0;
    for (int64_t m = 0; m < W; ++m) z[j] += creal(row[m]) * re[m] - cimag(row[m]) * im[m];
    if (!isfinite(z[j])) return 1;
  }
  for (int i = 0; i < 5; ++i)
    if (fabs(z[c->bounded[i]]) > c->bounds[i]) return 1;
  return 0;
}

HOT void keep_interval(interval *list, int64_t *n, const double *re, const double *im, int64_t W, int region,
                          const double *a, double magnitude) {
  interval *v = &list[(*n)++];
  for (int64_t m = 0; m < W; ++m) v->eta[m] = CMPLX(re[m], im[m]);
  memcpy(v->a, a, sizeof v->a);
  v->region = region;
  v->magnitude = magnitude;
}

/* One run (speed index s, roll input g) of sweeps.free_play_peak_sweep from modal state eta in `region` with
 * (theta, theta') previous: its peak |y''| (peak) or that it left the model's domain (diverged); the same steps,
 * events, sample maxima, crest refinements and escape checks, chunk by chunk, as the numpy sweep, nothing held per
 * sample. Returns 0, 1 after more than MAX_CROSSINGS crossings in a step, -1 without memory. */
CLONES int64_t free_play_run(const Tables *t, const run_settings *c, const roll_grid *g, int64_t s, const cplx *eta,
                      int64_t region, const double *previous, double *peak_out, uint8_t *diverged) {
  const int64_t W = t->width, width = W <= STEP_WIDTH ? STEP_WIDTH : W, P = t->substeps + 1;
  step_table tables[2];
  fill_step_table(t, table(s, 0), &tables[0]);
  fill_step_table(t, table(s, 1), &tables[1]);
  interval *kept = malloc(sizeof(interval) * (size_t)(2 * c->chunk + 2));
  double *U = malloc(sizeof(double) * (size_t)(2 * c->chunk + 2)), *DU = U + c->chunk + 1;
  if (kept == NULL || U == NULL) { free(kept); free(U); return -1; }
  /* the samples k-2, k-1, k of the chunk: states, regions, |y''|; the steps k-2, k-1 (into k-1, k): input, event */
  double re_store[3][MAX_WIDTH] = {{0}}, im_store[3][MAX_WIDTH] = {{0}}, a_store[3][4] = {{0}}, mag[3] = {0, 0, 0};
  double *re[3] = {re_store[0], re_store[1], re_store[2]}, *im[3] = {im_store[0], im_store[1], im_store[2]};
  double *a[3] = {a_store[0], a_store[1], a_store[2]}; /* rotated, never copied */
  int reg[3] = {0, 0, (int)region}, event[3] = {0, 0, 0};
  split(eta, W, re[2], im[2]);
  double theta = previous[0], rate = previous[1], top = 0.0;
  int64_t status = 0;
  *diverged = 0;
  for (int64_t start = 0; start < c->steps; start += c->chunk) {
    const int64_t stop = start + c->chunk < c->steps ? start + c->chunk : c->steps, span = stop - start;
    const int64_t first = c->counted_from - start > 0 ? c->counted_from - start : 0; /* chunk-local */
    for (int64_t k = 0; k <= span; ++k) roll_input_at(g, start + k, &U[k], &DU[k]);
    double chunk_top = top; /* the running peak: previous chunks, this chunk's counted events and samples so far */
    int64_t n = 0;
    for (int64_t k = 0; k <= span; ++k) {
      double y; /* Re(w . eta) at sample k */
      if (k > 0) { /* the step k-1 -> k */
        double *oldest_re = re[0], *oldest_im = im[0], *oldest_a = a[0]; /* shift the window */
        for (int i = 0; i < 2; ++i)
          re[i] = re[i + 1], im[i] = im[i + 1], a[i] = a[i + 1], mag[i] = mag[i + 1], reg[i] = reg[i + 1],
          event[i] = event[i + 1];
        re[2] = oldest_re, im[2] = oldest_im, a[2] = oldest_a;
        double *step_a = a[1];
        hermite_step(U[k - 1], U[k], DU[k - 1], DU[k], t->step, step_a);
        const int from = reg[1];
        const step_table *kind = &tables[from != GAP];
        double ends[3]; /* theta, theta', Re(w . eta) at sample k */
        if (width == STEP_WIDTH)
          plain_step(STEP_WIDTH, kind, step_a, torque_of(from, t->moment), re[1], im[1], re[2], im[2], ends);
        else
          plain_step(W, kind, step_a, torque_of(from, t->moment), re[1], im[1], re[2], im[2], ends);
        reg[2] = from;
        event[1] = may_leave_row(t, from, theta, rate, ends[0], ends[1]);
        if (event[1]) {
          cplx start_state[MAX_WIDTH], plain[MAX_WIDTH], end[MAX_WIDTH];
          for (int64_t m = 0; m < W; ++m) start_state[m] = CMPLX(re[1][m], im[1][m]), plain[m] = CMPLX(re[2][m], im[2][m]);
          const int counted = start + k - 1 >= c->counted_from;
          double inside = 0.0;
          int end_region;
          const double angles[4] = {theta, rate, ends[0], ends[1]};
          if (resolve_row(t, s, from, start_state, step_a, plain, angles, counted, chunk_top, end, &end_region,
                          &inside)) {
            status = 1;
            break;
          }
          split(end, W, re[2], im[2]);
          reg[2] = end_region;
          const step_table *now = &tables[end_region != GAP];
          ends[0] = projection(now->theta_re, now->theta_im, re[2], im[2], W);
          ends[1] = projection(now->rate_re, now->rate_im, re[2], im[2], W);
          ends[2] = projection(now->weight_re, now->weight_im, re[2], im[2], W);
          if (counted) chunk_top = np_max(chunk_top, inside);
        }
        theta = ends[0], rate = ends[1], y = ends[2];
      } else {
        const step_table *now = &tables[reg[2] != GAP];
        y = projection(now->weight_re, now->weight_im, re[2], im[2], W);
      }
      mag[2] = fabs(y + t->input_row[s] * U[k] + t->force_row[s] * torque_of(reg[2], t->moment));
      if (k >= first) chunk_top = np_max(chunk_top, mag[2]);
      /* sample k-1 a crest (a local maximum, or the first counted one) above threshold of the running peak (a
       * superset of those above threshold of the chunk's peak): keep its steps that changed no region */
      if (k >= 1 && k - 1 >= first && (k - 1 == first || (mag[1] >= mag[0] && mag[1] >= mag[2]))
          && mag[1] >= c->threshold * chunk_top) {
        if (k - 1 > first && !event[0]) keep_interval(kept, &n, re[0], im[0], W, reg[0], a[0], mag[1]);
        if (!event[1]) keep_interval(kept, &n, re[1], im[1], W, reg[1], a[1], mag[1]);
      }
    }
    if (status) break;
    if (first <= span) { /* the chunk's last sample is a crest too */
      if (span > first && !event[1] && mag[2] >= c->threshold * chunk_top)
        keep_interval(kept, &n, re[1], im[1], W, reg[1], a[1], mag[2]);
      const double bar = c->threshold * chunk_top;
      double ys[MAX_POINTS], refined = chunk_top;
      for (int64_t i = 0; i < n; ++i) {
        if (!(kept[i].magnitude >= bar)) continue;
        const int kind = kept[i].region != GAP;
        scan(t, table(s, kind), 1, 0, P, kept[i].eta, kept[i].a, torque_of(kept[i].region, t->moment), ys);
        for (int64_t p = 0; p < P; ++p) ys[p] = fabs(ys[p]);
        refined = np_max(refined, refined_top(ys, P));
      }
      top = refined;
    } else {
      top = chunk_top;
    }
    if (escaped(t, c, table(s, reg[2] != GAP), re[2], im[2])) {
      *diverged = 1;
      break;
    }
    /* the chunk's last sample is the next chunk's first: its state stays at window index 2 */
  }
  *peak_out = top;
  free(kept);
  free(U);
  return status;
}

/* A real (empty) extension module, so the import system finds the library wherever the package is
 * installed (venv, colcon install space); free_play_kernel.py then loads it with ctypes. */
static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_free_play_kernel", "compiled free-play stepping", -1,
                                    NULL, NULL, NULL, NULL, NULL};
PyMODINIT_FUNC PyInit__free_play_kernel(void) { return PyModule_Create(&module); }
