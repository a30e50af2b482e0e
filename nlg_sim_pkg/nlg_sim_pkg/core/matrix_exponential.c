/* e^X of a small dense real matrix: the [13/13] Pade approximant with scaling and squaring
 * (Higham 2005, Algorithm 2.3, degree 13 only), the same steps as matrix_exponential.py's numpy
 * version, which stays the reference (tests/unit/test_matrix_exponential_kernel.py). The live gear
 * node's exact stepper takes one exponential of a 10 x 10 block a step when N' follows the runway;
 * in numpy that is about a dozen array calls (~50-100 us), here a few microseconds.
 *
 * Layout: row-major (C-contiguous) n x n doubles; n <= MAX_N. The solve (V - U) R = V + U is
 * Gaussian elimination with partial pivoting. Loaded with ctypes (matrix_exponential.py); built as
 * an otherwise empty extension module by nlg_sim_pkg/setup.py (pip and colcon alike).
 */
#include <Python.h>
#include <math.h>
#include <string.h>

#define MAX_N 32

static const double THETA_13 = 5.371920351148152;
static const double B[14] = {64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0,
                             129060195264000.0,   10559470521600.0,    670442572800.0,     33522128640.0,
                             1323241920.0,        40840800.0,          960960.0,           16380.0,
                             182.0,               1.0};

static void matmul(int n, const double *a, const double *b, double *out) {
  for (int i = 0; i < n; i++) {
    for (int j = 0; j < n; j++) out[i * n + j] = 0.0;
    for (int k = 0; k < n; k++) {
      const double aik = a[i * n + k];
      for (int j = 0; j < n; j++) out[i * n + j] += aik * b[k * n + j];
    }
  }
}

/* out = x e^... : returns 0, or -1 if n is out of range or the Pade denominator is singular. */
int matrix_exponential(int n, const double *x, double *out) {
  if (n < 1 || n > MAX_N) return -1;
  const int nn = n * n;
  double a[MAX_N * MAX_N], a2[MAX_N * MAX_N], a4[MAX_N * MAX_N], a6[MAX_N * MAX_N];
  double t1[MAX_N * MAX_N], t2[MAX_N * MAX_N], u[MAX_N * MAX_N], v[MAX_N * MAX_N];
  double norm = 0.0; /* the 1-norm: the largest column sum of |x| */
  for (int j = 0; j < n; j++) {
    double column = 0.0;
    for (int i = 0; i < n; i++) column += fabs(x[i * n + j]);
    if (column > norm) norm = column;
  }
  int squarings = 0;
  if (norm > THETA_13) squarings = (int)ceil(log2(norm / THETA_13));
  const double scale = ldexp(1.0, -squarings);
  for (int i = 0; i < nn; i++) a[i] = x[i] * scale;
  matmul(n, a, a, a2);
  matmul(n, a2, a2, a4);
  matmul(n, a4, a2, a6);
  /* u = a (a6 (b13 a6 + b11 a4 + b9 a2) + b7 a6 + b5 a4 + b3 a2 + b1 I) */
  for (int i = 0; i < nn; i++) t1[i] = B[13] * a6[i] + B[11] * a4[i] + B[9] * a2[i];
  matmul(n, a6, t1, t2);
  for (int i = 0; i < nn; i++) t2[i] += B[7] * a6[i] + B[5] * a4[i] + B[3] * a2[i];
  for (int i = 0; i < n; i++) t2[i * n + i] += B[1];
  matmul(n, a, t2, u);
  /* v = a6 (b12 a6 + b10 a4 + b8 a2) + b6 a6 + b4 a4 + b2 a2 + b0 I */
  for (int i = 0; i < nn; i++) t1[i] = B[12] * a6[i] + B[10] * a4[i] + B[8] * a2[i];
  matmul(n, a6, t1, v);
  for (int i = 0; i < nn; i++) v[i] += B[6] * a6[i] + B[4] * a4[i] + B[2] * a2[i];
  for (int i = 0; i < n; i++) v[i * n + i] += B[0];
  /* solve (v - u) r = (v + u): t1 = v - u (factored in place), out = v + u (the right-hand sides) */
  for (int i = 0; i < nn; i++) {
    t1[i] = v[i] - u[i];
    out[i] = v[i] + u[i];
  }
  for (int k = 0; k < n; k++) {
    int pivot = k;
    for (int i = k + 1; i < n; i++)
      if (fabs(t1[i * n + k]) > fabs(t1[pivot * n + k])) pivot = i;
    if (t1[pivot * n + k] == 0.0) return -1;
    if (pivot != k) {
      for (int j = 0; j < n; j++) {
        double s = t1[k * n + j]; t1[k * n + j] = t1[pivot * n + j]; t1[pivot * n + j] = s;
        s = out[k * n + j]; out[k * n + j] = out[pivot * n + j]; out[pivot * n + j] = s;
      }
    }
    for (int i = k + 1; i < n; i++) {
      const double f = t1[i * n + k] / t1[k * n + k];
      if (f == 0.0) continue;
      for (int j = k; j < n; j++) t1[i * n + j] -= f * t1[k * n + j];
      for (int j = 0; j < n; j++) out[i * n + j] -= f * out[k * n + j];
    }
  }
  for (int k = n - 1; k >= 0; k--) {
    for (int j = 0; j < n; j++) {
      double s = out[k * n + j];
      for (int m = k + 1; m < n; m++) s -= t1[k * n + m] * out[m * n + j];
      out[k * n + j] = s / t1[k * n + k];
    }
  }
  for (int s = 0; s < squarings; s++) {
    matmul(n, out, out, t2);
    memcpy(out, t2, sizeof(double) * nn);
  }
  return 0;
}

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_matrix_exponential", "compiled matrix exponential",
                                    -1, NULL, NULL, NULL, NULL, NULL};
PyMODINIT_FUNC PyInit__matrix_exponential(void) { return PyModule_Create(&module); }
