"""Fixtures of the physics-core tests (numpy only, no ROS graph).

``independent`` is a second derivation of the linear gear, written from the scalar equations
(docs/physics.md, paper Eqs 14-24) term by term and solved as a quadratic eigenproblem: the
tests compare the code's matrices, eigenvalues and critical speeds with it instead of with
numbers printed once. ``analyze`` runs ``nlg-analyze`` in this process.
"""

from __future__ import annotations

import json
import math
import os
import sys
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest
import scipy.linalg

from nlg_sim_pkg.config_files import config_file
from nlg_sim_pkg.core import parameters
from nlg_sim_pkg.core.parameters import GearParameters


@pytest.fixture(scope="session")
def baseline() -> parameters.ParameterSet:
    return parameters.load(config_file("baseline.yaml"))


@pytest.fixture(scope="session")
def gear(baseline: parameters.ParameterSet) -> GearParameters:
    return baseline.gear


# --- a second derivation of the linear model -----------------------------------------------

class IndependentDerivation:
    """The linear gear from the scalar equations, with no use of gear_model or stability.

    Each equation is a residual of (x, x', x'') with x = (y, theta, alpha, Delta, psi); it is
    linear and homogeneous, so its coefficient matrices are its responses to unit vectors.
    Eigenvalues come from the 10x10 companion pencil (two infinite ones: the massless tyre
    rows), not from the code's exact 8-state elimination.
    """

    @staticmethod
    def residuals(p: GearParameters, speed: float, x: np.ndarray, xd: np.ndarray, xdd: np.ndarray, *,
                  wheels: str = "dual", torsion: str = "linear", printed_eq25: bool = False) -> np.ndarray:
        y, theta, alpha, delta, psi = x
        yd, thetad, alphad, deltad, psid = xd
        ydd, thetadd, alphadd = xdd[:3]
        trail = p.L + p.R * math.sin(p.gamma)
        f_n = p.K_Delta * delta + p.C_Delta * deltad  # Eq. 8
        m_psi = p.K_psi * psi + p.C_psi * psid  # Eq. 9
        dual = 2 * p.K_Zt * p.L_aw**2 * alpha if wheels == "dual" else 0.0
        m_a = dual - p.N * (p.R * alpha - delta)  # Eq. 19 (dual) / Eq. 11 (single), N' = N
        m_dw_theta = m_a * (math.sin(p.gamma) + p.mu_r * math.cos(p.gamma))  # Eqs 12-13, 21
        m_dw_alpha = m_a * (math.cos(p.gamma) - p.mu_r * math.sin(p.gamma))
        m_theta = p.K_theta * theta if torsion == "linear" else 0.0  # the in-gap system: no spring
        # printed Eq. 25, row y: K_Delta missing, C_Delta kept
        f_n_row_y = p.C_Delta * deltad if printed_eq25 else f_n
        eq14 = p.m * ydd + p.m * p.L_cg * thetadd + p.C_S * yd + p.K_S * y + f_n_row_y
        eq22 = (p.I * thetadd + p.m * p.L_cg * ydd + (p.C_theta + p.C_Sh) * thetad + m_theta
                - speed / p.R * p.I_P * alphad + m_dw_theta + m_psi + f_n * trail)
        eq23 = (p.I_alpha * alphadd + p.C_alpha * alphad + p.K_alpha * alpha + m_dw_alpha
                + speed / p.R * p.I_P * thetad + f_n * p.R * math.cos(p.gamma))
        eq17 = p.C * f_n - (p.C1 * psid + psi)
        if printed_eq25:  # printed row Delta: -(Eq. 17) with an R under alpha'
            eq17 = -eq17 + p.R * alphad
        eq18 = yd + trail * thetad + p.R * alphad - deltad + speed * (theta - psi)
        return np.array([eq14, eq22, eq23, eq17, eq18])

    def matrices(self, p: GearParameters, speed: float, **variant: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(M, C, K) of M x'' + C x' + K x = 0, column j = residual of the unit vector e_j."""
        def column(j: int, slot: int) -> np.ndarray:  # slot 0: x, 1: x', 2: x''
            arguments = [np.zeros(5), np.zeros(5), np.zeros(5)]
            arguments[slot] = np.eye(5)[j]
            return self.residuals(p, speed, *arguments, **variant)

        m, c, k = (np.column_stack([column(j, slot) for j in range(5)]) for slot in (2, 1, 0))
        return m, c, k

    def eigenvalues(self, p: GearParameters, speed: float, **variant: Any) -> np.ndarray:
        """Finite roots of det(lambda^2 M + lambda C + K) = 0."""
        m, c, k = self.matrices(p, speed, **variant)
        a = np.block([[np.zeros((5, 5)), np.eye(5)], [-k, -c]])
        b = np.block([[np.eye(5), np.zeros((5, 5))], [np.zeros((5, 5)), m]])
        values = scipy.linalg.eig(a, b, right=False)
        return values[np.isfinite(values)]

    def first_onset(self, p: GearParameters, high_kmh: float, step_kmh: float = 0.5,
                    **variant: Any) -> tuple[float, float] | None:
        """(speed km/h, frequency Hz) where the largest real part first turns positive, None if
        it stays negative up to high_kmh.

        A scan in steps of step_kmh, starting one step above 0 (V = 0 has an exact zero
        eigenvalue), finds the first unstable sample; bisection on the sign of the largest real
        part then narrows the change down to 1e-12 of the speed.
        """
        def unstable(speed_kmh: float) -> bool:
            return bool(self.eigenvalues(p, speed_kmh / 3.6, **variant).real.max() > 0)

        if unstable(step_kmh):
            raise AssertionError(f"already unstable at {step_kmh} km/h")
        low = step_kmh
        while not unstable(low + step_kmh):
            low += step_kmh
            if low >= high_kmh:
                return None
        high = low + step_kmh
        while high - low > 1e-12 * high:
            middle = 0.5 * (low + high)
            low, high = (low, middle) if unstable(middle) else (middle, high)
        speed = 0.5 * (low + high)
        values = self.eigenvalues(p, speed / 3.6, **variant)
        return float(speed), float(abs(values[np.argmax(values.real)].imag) / (2 * math.pi))


@pytest.fixture(scope="session")
def independent() -> IndependentDerivation:
    return IndependentDerivation()


# --- nlg-analyze in this process -----------------------------------------------------------

@dataclass(frozen=True)
class CliRun:
    code: int
    out: str
    err: str

    def json(self) -> Any:
        return json.loads(self.out)


def _process_state() -> dict[str, Any]:
    """What a command could leave changed for the tests that run after it in this process."""
    import matplotlib
    import matplotlib.pyplot as plt
    from threadpoolctl import threadpool_info

    return {
        "cwd": os.getcwd(),
        "environ": dict(os.environ),
        "argv": list(sys.argv),
        "numpy print options": np.get_printoptions(),
        "numpy error handling": np.geterr(),
        "warnings filters": list(warnings.filters),
        "matplotlib backend": matplotlib.get_backend(),
        "matplotlib rcParams": dict(matplotlib.rcParams),
        "open figures": plt.get_fignums(),
        "BLAS threads": [(i["internal_api"], i["num_threads"]) for i in threadpool_info()],
    }


@pytest.fixture
def analyze(capsys: pytest.CaptureFixture[str]) -> Callable[..., CliRun]:
    """run(*argv) -> CliRun: nlg_sim_pkg.tools.analyze.main(argv) with its stdout/stderr captured.

    Fails the test if the command changed process-wide state, and puts cwd and the environment
    back either way so that a leak cannot reach later tests.
    """
    from nlg_sim_pkg.tools import analyze as cli
    from nlg_sim_pkg.tools import plots  # noqa: F401  selects the Agg backend (analyze imports it only to draw)

    def run(*argv: str) -> CliRun:
        before = _process_state()
        capsys.readouterr()
        try:
            code = cli.main(list(argv))
        finally:
            out, err = capsys.readouterr()
            after = _process_state()
            os.chdir(before["cwd"])
            os.environ.clear()
            os.environ.update(before["environ"])
        changed = [key for key in before if before[key] != after[key]]
        assert not changed, f"nlg-analyze {' '.join(argv)} changed {', '.join(changed)}"
        return CliRun(code, out, err)

    return run
