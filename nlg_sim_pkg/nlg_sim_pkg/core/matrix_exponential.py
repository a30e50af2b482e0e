"""e^X in numpy alone: the [13/13] Pade approximant with scaling and squaring (Higham 2005, Algorithm 2.3).

Why not scipy.linalg.expm: importing scipy.linalg costs every live node about 26 MB of resident memory
and 0.17 s of start-up (bench/README.md, "Figures behind design choices"), and the gear node's exact
stepper (exact_stepper.py) needs only this. For ||X||_1 <= THETA_13 the [13/13] approximant is accurate
to the unit roundoff in exact arithmetic (Higham's backward-error bound); larger X is scaled by 2^-s
first and the result squared s times. The lower-degree shortcuts of Higham's algorithm are left out (the
stepper's balanced blocks have norms of about 2, where degree 13 costs two matrix products more).

The same steps are compiled (matrix_exponential.c, built by setup.py as the free-play kernel is, and
loaded with ctypes): :func:`expm` uses them when built, for the live node's 10 x 10 blocks a few
microseconds instead of the numpy version's ~50-100 (about a dozen array calls); :func:`expm_numpy`
stays the reference (the two agree to rounding: tests/unit/test_matrix_exponential_kernel.py).
"""

from __future__ import annotations

import ctypes
import math
from functools import cache

import numpy as np

from . import compiled_library

THETA_13 = 5.371920351148152
_PADE_13 = (64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0,
            129060195264000.0, 10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0, 40840800.0,
            960960.0, 16380.0, 182.0, 1.0)


MAX_COMPILED = 32  # the C version's largest n (fixed-size work arrays)


@cache
def _compiled() -> ctypes.CDLL | None:
    lib = compiled_library.load("_matrix_exponential")
    if lib is None:
        return None
    lib.matrix_exponential.argtypes = [ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p]
    lib.matrix_exponential.restype = ctypes.c_int
    return lib


def compiled_available() -> bool:
    return _compiled() is not None


def expm(x: np.ndarray) -> np.ndarray:
    """The matrix exponential of a square real matrix (compiled when built, else numpy)."""
    lib = _compiled()
    x = np.ascontiguousarray(x, dtype=float)
    if lib is None or not 1 <= x.shape[0] <= MAX_COMPILED or x.ndim != 2 or x.shape[0] != x.shape[1]:
        return expm_numpy(x)
    out = np.empty_like(x)
    if lib.matrix_exponential(x.shape[0], x.ctypes.data, out.ctypes.data) != 0:
        return expm_numpy(x)  # a singular Pade denominator: let numpy's solve say so
    return out


def expm_numpy(x: np.ndarray) -> np.ndarray:
    """The matrix exponential of a square real matrix, numpy alone (the reference)."""
    x = np.asarray(x, dtype=float)
    norm = float(np.max(np.sum(np.abs(x), axis=0))) if x.size else 0.0
    squarings = max(0, math.ceil(math.log2(norm / THETA_13))) if norm > THETA_13 else 0
    a = x / 2.0**squarings
    b = _PADE_13
    eye = np.eye(a.shape[0])
    a2 = a @ a
    a4 = a2 @ a2
    a6 = a4 @ a2
    u = a @ (a6 @ (b[13] * a6 + b[11] * a4 + b[9] * a2) + b[7] * a6 + b[5] * a4 + b[3] * a2 + b[1] * eye)
    v = a6 @ (b[12] * a6 + b[10] * a4 + b[8] * a2) + b[6] * a6 + b[4] * a4 + b[2] * a2 + b[0] * eye
    result = np.linalg.solve(v - u, v + u)
    for _ in range(squarings):
        result = result @ result
    return result
