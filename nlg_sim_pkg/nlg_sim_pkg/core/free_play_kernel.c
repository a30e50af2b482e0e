/* Compiled exact piecewise stepping of the free-play model: the loops of piecewise.py's
 * FreePlayStepper (may_leave, resolve, advance) one row at a time, on the stepper's tables.
 *
 * The numpy methods of piecewise.py are the reference; this file evaluates the same formulas per
 * row, with sums in another order and the Gauss-Legendre exponentials as products of two (the
 * differences are rounding, tests/unit/test_free_play_kernel.py); see free_play_kernel.py for why
 * it is C and how it is built and loaded.
 *
 * Layout: every table is C-contiguous as FreePlayStepper holds it; complex tables are
 * double complex (numpy complex128). S speeds, 2 kinds (0 gap, 1 contact), I + 1 sub-points,
 * W modes.
 */
#include <Python.h>
#include <complex.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

#define GAP 0
#define PLUS 1
#define MINUS 2
#define MAX_WIDTH 16 /* modes per region (the gear has 8 states) */
#define MAX_POINTS 1025 /* sub-points per step, ends included */
#define MAX_CROSSINGS 16 /* as piecewise.py: more means the step is far too large */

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
} Tables;

static const double GAUSS_NODES[3] = {-0.7745966692414834, 0.0, 0.7745966692414834};
static const double GAUSS_WEIGHTS[3] = {5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0};

static int region_of(double theta, double gap) { return theta >= gap ? PLUS : (theta <= -gap ? MINUS : GAP); }
static double torque_of(int region, double moment) {
  return region == PLUS ? moment : (region == MINUS ? -moment : 0.0);
}
/* np.maximum: NaN from either side wins */
static double np_max(double a, double b) { return (a >= b || isnan(a)) ? a : b; }
static double polynomial(const double *a, double r) { return a[0] + r * (a[1] + r * (a[2] + r * a[3])); }
/* complex products by the plain formula, as numpy forms them (no C99 Annex G NaN recovery, which
 * puts a branch in every product and keeps gcc from vectorising) */
static inline cplx cmul(cplx a, cplx b) {
  return CMPLX(creal(a) * creal(b) - cimag(a) * cimag(b), creal(a) * cimag(b) + cimag(a) * creal(b));
}
static inline double real_of_product(cplx a, cplx b) { return creal(a) * creal(b) - cimag(a) * cimag(b); }
static int64_t table(int64_t s, int kind) { return s * 2 + kind; } /* (S, 2) index */

/* Full modal state at sub-point `offset` of a segment from eta with input coefficients a. */
static void states(const Tables *t, int64_t sk, int64_t offset, const cplx *eta, const double *a, double torque,
                   cplx *out) {
  const int64_t W = t->width, row = sk * (t->substeps + 1) + offset;
  const cplx *decay = t->decay + row * W, *force = t->force_response + row * W;
  const cplx *input = t->input_response + row * W * 4;
  for (int64_t m = 0; m < W; ++m) {
    cplx forced = input[4 * m] * a[0] + input[4 * m + 1] * a[1] + input[4 * m + 2] * a[2] + input[4 * m + 3] * a[3];
    out[m] = cmul(decay[m], eta[m]) + forced + force[m] * torque;
  }
}

/* Row q (0: theta, 1: y'') of the projected values at the sub-points 0..count-1 of a segment
 * (piecewise.py projected), one vectorised pass per table row. */
static void scan(const Tables *t, int64_t sk, int q, int64_t count, const cplx *eta, const double *a, double torque,
                 double *out) {
  const int64_t W = t->width, points = t->substeps + 1;
  const double *decay = t->scan_decay + (sk * 2 + q) * 2 * W * points;
  const double *input = t->scan_input + (sk * 2 + q) * 4 * points, *force = t->scan_force + (sk * 2 + q) * points;
  for (int64_t i = 0; i < count; ++i) out[i] = 0.0;
  for (int64_t m = 0; m < W; ++m) {
    const double re = creal(eta[m]), im = cimag(eta[m]), *row_re = decay + 2 * m * points, *row_im = row_re + points;
    for (int64_t i = 0; i < count; ++i) out[i] += row_re[i] * re + row_im[i] * im;
  }
  for (int j = 0; j < 4; ++j)
    for (int64_t i = 0; i < count; ++i) out[i] += input[j * points + i] * a[j];
  for (int64_t i = 0; i < count; ++i) out[i] += force[i] * torque;
}

static void shift_coefficients(double *a, double start) {
  static const double choose[4][4] = {{1, 0, 0, 0}, {1, 1, 0, 0}, {1, 2, 1, 0}, {1, 3, 3, 1}};
  const double power[4] = {1.0, start, start * start, start * start * start};
  double out[4] = {0.0, 0.0, 0.0, 0.0};
  for (int j = 0; j < 4; ++j)
    for (int k = 0; k <= j; ++k) out[k] += a[j] * choose[j][k] * power[j - k];
  memcpy(a, out, sizeof out);
}

/* s in [0, 1] where the Hermite cubic through (p0, m0), (p1, m1) meets edge (piecewise.py _cubic_root). */
static double cubic_root(double p0, double m0, double p1, double m1, double edge) {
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
static int may_leave_row(const Tables *t, int region, double p0, double d0, double p1, double d1) {
  double m0 = d0 * t->step, m1 = d1 * t->step;
  double c1 = m0, c2 = 3 * (p1 - p0) - 2 * m0 - m1, c3 = 2 * (p0 - p1) + m0 + m1;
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

/* piecewise.py resolve for one row: exact end state, region and max |y''| of a step that may
 * change region. Returns 0, or -1 after MAX_CROSSINGS crossings within the step. */
static int resolve_row(const Tables *t, int64_t s, int region, const cplx *eta_start, const double *coefficients,
                       cplx *eta_end, int *region_end, double *peak_out) {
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
    int64_t exit = -1;
    scan(t, sk, 0, last + 1, eta, shifted, torque, thetas);
    for (int64_t k = 1; k <= last && exit < 0; ++k)
      if (region_of(thetas[k], t->gap) != region) exit = k;
    const int64_t inside = exit < 0 ? last + 1 : exit; /* the sub-points before the exit */
    scan(t, sk, 1, inside, eta, shifted, torque, ys); /* y'' only where it counts */
    for (int64_t k = 0; k < inside; ++k) peak = np_max(peak, fabs(ys[k]));
    if (exit > 0) theta_before = thetas[exit - 1], theta_after = thetas[exit];
    if (exit < 0) { /* no crossing left: the state at the step end */
      states(t, sk, last, eta, shifted, torque, eta_end);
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
    double u_edge = polynomial(shifted, local * delta);
    const cplx *weights = t->acceleration_weights + sk * W;
    double y_edge = 0.0;
    for (int64_t m = 0; m < W; ++m) y_edge += real_of_product(at_edge[m], weights[m]);
    y_edge += t->input_row[s] * u_edge + t->force_row[s] * torque;
    peak = np_max(peak, fabs(y_edge)); /* y'' is continuous across the edge */
    double z[8];
    for (int j = 0; j < 8; ++j) {
      const cplx *row = t->to_state + (sk * 8 + j) * W;
      z[j] = 0.0;
      for (int64_t m = 0; m < W; ++m) z[j] += real_of_product(row[m], at_edge[m]);
    }
    z[t->theta] = edge;
    const int new_region = region == GAP ? (edge > 0 ? PLUS : MINUS) : GAP;
    const int64_t nk = table(s, new_region != GAP);
    const double new_torque = torque_of(new_region, t->moment);
    const cplx *lam_new = t->eigenvalues + nk * W, *b_new = t->input_modal + nk * W, *f_new = t->force_modal + nk * W;
    /* carry the new region's state from the crossing to sub-point `exit` (3-point Gauss-Legendre) */
    double length = (1.0 - frac) * span, u_nodes[3];
    for (int q = 0; q < 3; ++q) u_nodes[q] = polynomial(shifted, (local + (1.0 - frac) * (1.0 + GAUSS_NODES[q]) / 2.0) * delta);
    for (int64_t m = 0; m < W; ++m) {
      const cplx *row = t->to_modal + (nk * W + m) * 8;
      cplx carried = 0.0, integral = 0.0;
      /* the lags are length (1 - g_q) / 2: e^{lam lag} from e^{lam length / 2} and e^{lam length sqrt(0.6) / 2}
       * (two exponentials, not four; equal to rounding) */
      const cplx half = cexp(lam_new[m] * (0.5 * length)), spread = cexp(lam_new[m] * (0.5 * length * GAUSS_NODES[2]));
      const cplx decays[3] = {cmul(half, spread), half, half / spread};
      for (int j = 0; j < 8; ++j) carried += row[j] * z[j];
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
    if (resolve_row(t, speed[i], (int)region[i], eta + i * W, a + 4 * i, out, &end_region, peak + i)) return 1 + i;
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
          if (resolve_row(t, s, reg, state, a, next, &end_region, &inside)) return 1 + i;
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

/* A real (empty) extension module, so the import system finds the library wherever the package is
 * installed (venv, colcon install space); free_play_kernel.py then loads it with ctypes. */
static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_free_play_kernel", "compiled free-play stepping", -1,
                                    NULL, NULL, NULL, NULL, NULL};
PyMODINIT_FUNC PyInit__free_play_kernel(void) { return PyModule_Create(&module); }
