"""Newmark-beta (the paper's scheme) against analytic solutions and the DOP853 reference."""

from __future__ import annotations

import numpy as np
import pytest

from nlg_sim_pkg.core.gear_model import GearModel, Torsion
from nlg_sim_pkg.core.integrators import NewmarkParameters, solve_free_play
from nlg_sim_pkg.core.parameters import GearParameters
from nlg_sim_pkg.core.reference import reference_solution
from nlg_sim_pkg.core.simulation import GearSimulator, SimulationDiverged, StepInputs

SPEED = 150 / 3.6


def forced(t: float) -> StepInputs:
    """Smooth roll-moment forcing at two frequencies (between and above the gear modes)."""
    return StepInputs(speed=SPEED, roll_moment=300 * np.sin(2 * np.pi * 20 * t) + 100 * np.sin(2 * np.pi * 63 * t))


def run(model: GearModel, dt: float, duration: float, z0: np.ndarray, inputs=forced) -> np.ndarray:
    sim = GearSimulator(model, dt, initial_state=z0, initial_inputs=inputs(0.0), integrator="newmark")
    n = int(round(duration / dt))
    states = np.empty((n + 1, 8))
    states[0] = sim.sample.state_vector()
    for k in range(1, n + 1):
        states[k] = sim.step(inputs(k * dt)).state_vector()
    return states


@pytest.mark.parametrize("torsion", [Torsion.LINEAR, Torsion.FREE_PLAY])
def test_newmark_converges_at_second_order(gear: GearParameters, torsion: Torsion) -> None:
    model = GearModel(gear, torsion=torsion)
    z0 = np.zeros(8)
    z0[1] = 2e-3  # 4 x theta_fp: crosses the free-play gap many times
    duration = 0.2
    t_ref = np.linspace(0.0, duration, 401)
    ref = reference_solution(model, t_ref, forced, z0).state
    errors = []
    for dt in (2.5e-4, 1.25e-4, 6.25e-5):
        states = run(model, dt, duration, z0)
        stride = int(round(0.0005 / dt))
        errors.append(np.max(np.abs(states[::stride] - ref), axis=0) / np.max(np.abs(ref), axis=0))
    errors = np.max(np.array(errors), axis=1)
    orders = np.log2(errors[:-1] / errors[1:])
    assert np.all(orders > 1.8) and np.all(orders < 2.4), (errors, orders)


def test_free_decay_of_a_mode_matches_its_eigenvalue(gear: GearParameters) -> None:
    model = GearModel(gear)
    speed = 100 / 3.6
    values, vectors = np.linalg.eig(model.first_order(speed).state_matrix)
    mode = np.argmin(np.abs(values - 1j * gear.lateral_frequency))  # the strut lateral mode
    lam, vec = values[mode], vectors[:, mode] * (1e-3 / abs(vectors[0, mode]))
    z0 = vec.real
    dt, duration = 5e-5, 0.25
    t = np.arange(int(round(duration / dt)) + 1) * dt
    analytic = np.real(vec[None, :] * np.exp(lam * t)[:, None])
    states = run(model, dt, duration, z0, inputs=lambda _t: StepInputs(speed=speed))
    scale = np.max(np.abs(analytic), axis=0)
    assert np.max(np.abs(states - analytic) / scale) < 2e-3
    # the amplitude decays at Re(lambda): log envelope ratio between two times
    late = np.max(np.abs(states[t > 0.2, 0]))
    early = np.max(np.abs(states[(t > 0.0) & (t < 0.05), 0]))
    measured = np.log(late / early) / 0.2
    assert measured == pytest.approx(lam.real, rel=0.08)


def test_trapezoidal_newmark_conserves_energy_with_gyroscopic_coupling(gear: GearParameters) -> None:
    # Undamped, tyre forces and normal load off (N enters with Delta, Eq. 19), no rolling
    # friction: M q'' + G(V) q' + K q = 0 with G skew, so
    # E = q'M q'/2 + q K q/2 is invariant, and the average-acceleration scheme keeps it exactly.
    p = gear.with_changes(C_S=0.0, C_theta=0.0, C_alpha=0.0, C_Sh=0.0, K_Delta=0.0, C_Delta=0.0,
                          K_psi=0.0, C_psi=0.0, mu_r=0.0, I_P=0.5, N=0.0)
    model = GearModel(p)
    s = model.second_order(SPEED)
    z0 = np.array([1e-3, 2e-3, -1e-3, 0.1, -0.5, 0.3, 0.0, 0.0])
    states = run(model, 2e-4, 0.5, z0, inputs=lambda _t: StepInputs(speed=SPEED))
    q, qd = states[:, :3], states[:, 3:6]
    m, k = s.mass[:3, :3], s.stiffness[:3, :3]
    energy = 0.5 * np.einsum("ni,ij,nj->n", qd, m, qd) + 0.5 * np.einsum("ni,ij,nj->n", q, k, q)
    assert np.ptp(energy) / energy[0] < 1e-10
    assert np.abs(s.damping[1, 2]) > 0  # the gyroscopic coupling is really there


def test_free_play_step_is_the_exact_root() -> None:
    k, gap = 5e4, 5e-4
    for theta0, h in ((1e-4, 1e-6), (2e-3, 1e-6), (-3e-3, 2e-5), (6e-4, 0.0)):
        force = solve_free_play(theta0, h, k, gap)
        theta = theta0 + h * force
        assert force == pytest.approx(-k * (theta - np.clip(theta, -gap, gap)), abs=1e-12)


def test_unstable_run_is_stopped_before_a_non_finite_state(gear: GearParameters) -> None:
    model = GearModel(gear, torsion=Torsion.IN_GAP)  # unstable at SPEED (test_stability)
    z0 = np.zeros(8)
    z0[1] = 1e-3
    sim = GearSimulator(model, 5e-4, initial_state=z0, initial_inputs=StepInputs(speed=SPEED))
    with pytest.raises(SimulationDiverged, match="beyond"):
        for _ in range(200_000):
            sample = sim.step(StepInputs(speed=SPEED))
            assert np.all(np.isfinite(sample.state_vector()))
    last = sim.sample
    assert np.all(np.isfinite(last.state_vector()))
    with pytest.raises(SimulationDiverged):
        sim.step(StepInputs(speed=SPEED))
    assert sim.reset().time == 0.0
    sim.step(StepInputs(speed=SPEED))  # runs again after reset


@pytest.mark.parametrize("bad", [float("nan"), float("inf")])
def test_non_finite_inputs_are_refused_without_touching_the_state(gear: GearParameters, bad: float) -> None:
    sim = GearSimulator(GearModel(gear), 1e-3, initial_inputs=StepInputs(speed=SPEED))
    before = sim.step(StepInputs(speed=SPEED, roll_moment=10.0))
    with pytest.raises(ValueError, match="roll_moment"):
        sim.step(StepInputs(speed=SPEED, roll_moment=bad))
    with pytest.raises(ValueError, match="speed"):
        sim.step(StepInputs(speed=-1.0))
    assert sim.sample is before


def textbook_newmark(model: GearModel, dt: float, scheme, x, v, qdd, speed, load, roll_moment, torque):
    """One Newmark-beta step spelled out from M, C(V), K(V, N'), with the free-play root of
    Eq. 24 found by trying its three linear pieces: the stepper's second derivation."""
    beta, gamma = scheme.beta, scheme.gamma
    s = model.second_order(speed, load)
    m, c, k = s.mass, s.damping, s.stiffness
    x_pred = x + np.r_[dt * v[:3] + dt * dt * (0.5 - beta) * qdd, dt * (1 - gamma) * v[3:]]
    v_pred = np.r_[v[:3] + dt * (1 - gamma) * qdd, 0.0, 0.0]
    dx = np.r_[[dt * dt * beta] * 3, [dt * gamma] * 2]
    dv = np.r_[[dt * gamma] * 3, [1.0] * 2]
    effective = k * dx + c * dv
    effective[:, :3] += m[:, :3]
    p = model.params

    def solution(moment: float) -> np.ndarray:
        f = np.array([0.0, torque - moment, -roll_moment, 0.0, 0.0])
        return np.linalg.solve(effective, f - c @ v_pred - k @ x_pred)

    u = solution(0.0)
    if model.torsion is Torsion.FREE_PLAY:
        for edge in (p.theta_fp, -p.theta_fp):  # engaged on one side: M = K (theta - edge)
            # theta is affine in M: theta(M) = theta(0) + M d theta/dM
            theta0 = (x_pred + dx * u)[1]
            slope = ((x_pred + dx * solution(1.0))[1] - theta0)
            moment = p.K_theta * (theta0 - edge) / (1.0 - p.K_theta * slope)
            theta = theta0 + slope * moment
            if (edge > 0 and theta > edge) or (edge < 0 and theta < edge):
                u = solution(moment)
                break
    return x_pred + dx * u, v_pred + dv * u, u[:3]


@pytest.mark.parametrize("scheme", [NewmarkParameters(), NewmarkParameters(beta=0.3, gamma=0.6)],
                         ids=["average-acceleration", "damped"])
@pytest.mark.parametrize("torsion", [Torsion.LINEAR, Torsion.FREE_PLAY, Torsion.IN_GAP])
def test_stepper_equals_the_textbook_newmark_step_with_changing_speed_and_load(gear, torsion, scheme):
    # the stepper precomputes the affine (1, V, N') matrices for its dt; the same step spelled out
    # from second_order() must agree to round-off, through free-play crossings, for a scheme with
    # gamma != 1 - gamma and beta != 1/2 - beta too (so no predictor coefficient can stand in for another)
    model = GearModel(gear, torsion=torsion)
    rng = np.random.default_rng(3)
    dt = 1e-3 if torsion is not Torsion.IN_GAP else 2e-4  # the in-gap gear is unstable: keep it short
    z0 = np.zeros(8)
    z0[1] = 3e-3
    sim = GearSimulator(model, dt, scheme=scheme, initial_state=z0, initial_inputs=StepInputs(speed=20.0),
                        integrator="newmark")
    crossings, engaged = 0, bool(sim.sample.free_play_contact)
    for k in range(1, 801):
        inputs = StepInputs(speed=20.0 + 0.05 * k, roll_moment=float(rng.normal(0, 200)),
                            vertical_force=float(rng.normal(0, 2000)), steering_torque=float(rng.normal(0, 5)))
        # step by step from the same state (the free-play run is chaotic: trajectories part at round-off)
        x, v, qdd = sim.sample.x, sim.sample.v, sim.sample.qdd
        sample = sim.step(inputs)
        x, v, qdd = textbook_newmark(model, dt, scheme, x, v, qdd, inputs.speed, gear.N - inputs.vertical_force,
                                     inputs.roll_moment, inputs.steering_torque)
        for got, want in ((sample.x, x), (sample.v, v), (sample.qdd, qdd)):  # each block on its own scale
            assert np.max(np.abs(got - want)) <= 1e-11 * np.max(np.abs(want)), (k, got, want)
        crossings += engaged != sample.free_play_contact
        engaged = sample.free_play_contact
    if torsion is Torsion.FREE_PLAY:
        assert crossings > 10  # the run really went in and out of the gap


def test_sample_arrays_are_read_only_snapshots(gear):
    sim = GearSimulator(GearModel(gear), 1e-3, initial_inputs=StepInputs(speed=30.0))
    first = sim.step(StepInputs(speed=30.0, roll_moment=100.0))
    kept = first.state_vector().copy()
    for array in (first.x, first.v, first.qdd):
        with pytest.raises(ValueError):
            array[0] = 1.0
    sim.step(StepInputs(speed=30.0, roll_moment=-100.0))
    assert np.array_equal(first.state_vector(), kept)
