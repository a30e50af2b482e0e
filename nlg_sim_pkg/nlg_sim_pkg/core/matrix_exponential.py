"""e^X in numpy alone: the [13/13] Pade approximant with scaling and squaring (Higham 2005, Algorithm 2.3).

Why not scipy.linalg.expm: importing scipy.linalg costs every live node about 26 MB of resident memory
and 0.17 s of start-up (bench/README.md, "Figures behind design choices"), and the gear node's exact
stepper (exact_stepper.py) needs only this. For ||X||_1 <= THETA_13 the [13/13] approximant is accurate
to the unit roundoff in exact arithmetic (Higham's backward-error bound); larger X is scaled by 2^-s
first and the result squared s times. The lower-degree shortcuts of Higham's algorithm are left out (the
stepper's balanced blocks have norms of about 2, where degree 13 costs two matrix products more).
"""

from __future__ import annotations

import math

import numpy as np

THETA_13 = 5.371920351148152
_PADE_13 = (64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0,
            129060195264000.0, 10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0, 40840800.0,
            960960.0, 16380.0, 182.0, 1.0)


def expm(x: np.ndarray) -> np.ndarray:
    """The matrix exponential of a square real matrix."""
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
