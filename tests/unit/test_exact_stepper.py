"""The exact stepper (core/exact_stepper.py) against DOP853 of the same held inputs, and its contract."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from nlg_sim_pkg.core import parameters
from nlg_sim_pkg.core.free_play_regions import in_gap as in_gap_model
from nlg_sim_pkg.core.gear_model import GearModel, Torsion
from nlg_sim_pkg.core.runway import RunwayRealisation, SpeedRamp, psd_for_class
from nlg_sim_pkg.core.scenario import SERIES, Scenario, run

STATES = SERIES[:8]


def held_reference(model: GearModel, series: dict[str, np.ndarray], z0: np.ndarray) -> np.ndarray:
    """DOP853 (rtol 1e-10) step by step, each step driven by the held inputs GearSimulator documents:
    the mean of the two end samples of speed, roll moment and vertical force (no steering torque);
    free play: restarted at every crossing of theta = +/-theta_fp in the other region's system."""
    p = model.params
    t = series["time"]
    mean = {k: 0.5 * (series[k][:-1] + series[k][1:]) for k in ("speed", "roll_moment", "vertical_force")}
    gap = p.theta_fp if model.torsion is Torsion.FREE_PLAY else np.inf
    in_gap = in_gap_model(model) if model.torsion is Torsion.FREE_PLAY else model
    events = []
    for edge in (gap, -gap):
        def crossing(_t: float, z: np.ndarray, edge: float = edge) -> float:
            return z[1] - edge
        crossing.terminal = True  # type: ignore[attr-defined]
        events.append(crossing)
    states = np.empty((t.size, 8))
    states[0] = z = z0
    for k in range(t.size - 1):
        system = in_gap.first_order(float(mean["speed"][k]), p.N - float(mean["vertical_force"][k]))
        a, yaw = system.state_matrix, system.force_matrix[:, 1]
        c = system.force_matrix[:, 2] * -mean["roll_moment"][k]

        def rate(_t: float, z: np.ndarray, a: np.ndarray = a, c: np.ndarray = c, yaw: np.ndarray = yaw) -> np.ndarray:
            return a @ z + c - yaw * (p.K_theta * (z[1] - min(max(z[1], -gap), gap)))  # Eq. 24

        if np.isinf(gap):
            def rate(_t: float, z: np.ndarray, a: np.ndarray = a, c: np.ndarray = c) -> np.ndarray:
                return a @ z + c

        t0 = t[k]
        while True:
            solution = solve_ivp(rate, (t0, t[k + 1]), z, method="DOP853", rtol=1e-10, atol=1e-15,
                                 events=events if np.isfinite(gap) else None)
            z = solution.y[:, -1]
            if solution.status == 0:
                break
            # restart just past the kink (the field is continuous there, only its slope jumps)
            t0 = float(solution.t[-1])
            z = z + rate(t0, z) * 1e-12
            t0 += 1e-12
        states[k + 1] = z
    return states


@pytest.mark.parametrize("torsion", [Torsion.LINEAR, Torsion.FREE_PLAY])
def test_exact_run_at_1ms_equals_dop853_of_the_held_inputs(baseline: parameters.ParameterSet,
                                                           torsion: Torsion) -> None:
    # a ramp (the speed changes every step) on a rough runway with N' = N - F_zex fed back (the load too):
    # a system that changes every step; free play from a yaw of 4 theta_fp (it crosses the gap edges)
    model = GearModel(baseline.gear, torsion=torsion)
    runway = RunwayRealisation.from_seed(psd_for_class("rough-correlated", baseline.runway.omega_o),
                                         baseline.runway.S_y, seed=7)
    z0 = np.zeros(8)
    z0[1] = 4 * baseline.gear.theta_fp
    scenario = Scenario(model, SpeedRamp(start_speed=10.0, end_speed=40.0, rate=30.0), duration=1.0, dt=1e-3,
                        runway=runway, nose_load=baseline.runway.N_ng, initial_state=z0)
    series = run(scenario).series
    assert series["time"].size == 1001
    assert np.ptp(series["speed"]) > 20 and np.ptp(series["vertical_load"]) > 0.1 * baseline.gear.N
    if torsion is Torsion.FREE_PLAY:
        assert np.count_nonzero(np.diff(series["free_play_contact"].astype(int))) > 50  # 122: in and out of the gap
    exact = np.column_stack([series[name] for name in STATES])
    reference = held_reference(model, series, z0)
    error = np.max(np.abs(exact - reference), axis=0) / np.max(np.abs(reference), axis=0)
    print(dict(zip(STATES, error)))
    assert np.all(error < 1e-6), dict(zip(STATES, error))


def test_numpy_matrix_exponential_equals_scipys_on_the_gears_blocks(baseline: parameters.ParameterSet) -> None:
    from scipy.linalg import expm as scipy_expm

    from nlg_sim_pkg.core.exact_stepper import _balancing_scale
    from nlg_sim_pkg.core.matrix_exponential import expm

    for torsion in (Torsion.LINEAR, Torsion.IN_GAP):
        system = GearModel(baseline.gear, torsion=torsion).first_order(60.0, 0.7 * baseline.gear.N)
        block = np.zeros((10, 10))
        block[:8, :8], block[:8, 8:] = system.state_matrix, system.force_matrix[:, 1:3]
        scale = _balancing_scale(block * 1e-3)
        balanced = block * 1e-3 / scale[:, None] * scale[None, :]
        assert np.max(np.sum(np.abs(balanced), axis=0)) < 10.0 < np.max(np.sum(np.abs(block * 1e-3), axis=0))
        for h in (1e-3, 1e-2, 0.3):  # no squaring, and several
            want = scipy_expm(block * h)
            got = expm(block * h / scale[:, None] * scale[None, :]) * (scale[:, None] / scale[None, :])
            assert np.max(np.abs(got - want)) <= 1e-12 * np.max(np.abs(want)), h
