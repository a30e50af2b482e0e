"""nlg-analyze lco-branch: branches of free-play cycles, a case with coexisting attractors against
independent time runs (DOP853, reference.py), and its one-line refusals."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from nlg_sim_pkg.config_files import config_file
from nlg_sim_pkg.core import parameters
from nlg_sim_pkg.core.gear_model import THETA, GearModel, Torsion
from nlg_sim_pkg.core.reference import reference_solution
from nlg_sim_pkg.core.simulation import StepInputs


def _config(tmp_path: Path, **gear: float) -> Path:
    document = yaml.safe_load(config_file("baseline.yaml").read_text())
    document["gear"].update(gear)
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(document))
    return path


def test_coexisting_attractors_at_183_kmh_with_5_percent_torsional_damping(analyze, tmp_path: Path) -> None:
    # issue 17's audit: zeta_theta = 5 %, 183 km/h: time runs settle on a 1.13 theta_fp cycle, a
    # 2 mrad start decays; the describing function returns nothing there
    config = _config(tmp_path, zeta_theta=0.05)
    png = tmp_path / "branch.png"
    result = analyze("lco-branch", "--config", str(config), "--speeds-kmh", "183:200", "--points", "10", "--json",
                     "--png", str(png))
    assert result.code == 0, result.err
    data = result.json()
    keys = ("speeds_kmh", "theta_amplitude", "theta_amplitude_over_fp", "period_s", "stable", "max_floquet_modulus",
            "branch")
    assert len({len(data[k]) for k in keys}) == 1 and data["folds_kmh"] == []
    at = [i for i, v in enumerate(data["speeds_kmh"]) if v == pytest.approx(183.0)]
    cycles = sorted((data["theta_amplitude_over_fp"][i], data["stable"][i], data["max_floquet_modulus"][i]) for i in at)
    assert len(cycles) == 2
    (small, small_stable, small_mu), (large, large_stable, large_mu) = cycles
    assert large_stable and large_mu < 1 and large == pytest.approx(1.13, rel=5e-3)
    assert not small_stable and small_mu > 1 and 1.0 < small < large  # the unstable cycle between
    assert all(data["equilibrium_stable"][i] for i in at)
    assert png.stat().st_size > 10_000
    # independent time runs: a small start ends on the stable cycle, a 2 mrad start decays to rest
    gear = parameters.load(config).gear
    model = GearModel(gear, torsion=Torsion.FREE_PLAY)
    for start, settles_on in ((1.2 * gear.theta_fp, large), (4.0 * gear.theta_fp, None)):
        z0 = np.zeros(8)
        z0[THETA] = start
        t = np.linspace(0.0, 0.6, 3001)
        theta = reference_solution(model, t, lambda _t: StepInputs(speed=183 / 3.6), z0, rtol=1e-8,
                                   atol=1e-12).state[:, THETA] / gear.theta_fp
        last, before = np.max(np.abs(theta[t >= 0.5])), np.max(np.abs(theta[(t >= 0.4) & (t < 0.5)]))
        if settles_on is None:
            assert last < before < 1.0  # inside the gap and still decaying: the rest state attracts
        else:
            assert last == pytest.approx(settles_on, rel=5e-3)


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["--start-amplitude", "4e-4"], "--start-amplitude 0.0004 rad is inside the free-play gap (theta_fp = 0.0005 rad)"),
        (["--speeds-kmh", "5:9"], "--speeds-kmh 5:9: no free-play limit cycle found in that range"),
        (["--speeds-kmh", "90:40"], "speed range needs LOW < HIGH, got '90:40'"),
        (["--speeds-kmh", "0:40"], "speed range needs 0 < LOW < HIGH km/h"),
        (["--points", "1"], "expected a whole number >= 2"),
    ],
)
def test_lco_branch_refuses_bad_input_in_one_line(analyze, args: list[str], fragment: str) -> None:
    result = analyze("lco-branch", *args)
    assert result.code == 2
    assert result.err.count("\n") == 1 and fragment in result.err, result.err
    assert result.out == ""


def test_lco_branch_without_free_play_says_so_in_one_line(analyze, tmp_path: Path) -> None:
    result = analyze("lco-branch", "--config", str(_config(tmp_path, theta_fp=0.0)))
    assert result.code == 2 and result.err.count("\n") == 1 and result.out == ""
    assert "gear.theta_fp = 0 rad: without free play the gear is linear and has no limit cycles" in result.err


def test_fold_of_cycles_is_where_the_pair_of_cycles_appears(analyze, tmp_path: Path) -> None:
    # zeta_theta = 6 %: the in-gap system is stable to 527 km/h; a stable and an unstable cycle are born together
    config = _config(tmp_path, zeta_theta=0.06)
    result = analyze("lco-branch", "--config", str(config), "--speeds-kmh", "300:330", "--points", "60",
                     "--start-amplitude", "5.7e-4", "--json")
    assert result.code == 0, result.err
    data = result.json()
    assert len(data["folds_kmh"]) == 1
    fold = data["folds_kmh"][0]
    assert 300 < fold < 330 and min(data["speeds_kmh"]) == pytest.approx(fold, abs=0.05)
    # the cycles above the fold: one stable, one unstable, their multipliers meeting 1 at the fold
    near = [i for i, v in enumerate(data["speeds_kmh"]) if fold < v < fold + 3]
    assert {data["stable"][i] for i in near} == {True, False}
    # independently of the continuation: shooting at a fixed speed from the fold's cycle finds two cycles
    # just above the fold and none just below it
    gear = parameters.load(config).gear
    model = GearModel(gear, torsion=Torsion.FREE_PLAY)
    from nlg_sim_pkg.core.affine_flow import FreePlayFlow
    from nlg_sim_pkg.core.periodic_orbit import NoReturn, harmonic_guess, shoot

    amplitude = data["fold_amplitude_over_fp"][0] * gear.theta_fp
    above = FreePlayFlow(model, (fold + 0.3) / 3.6)
    found = {}
    for f in (0.96, 0.98, 1.0, 1.02):
        orbit = shoot(above, harmonic_guess(above, amplitude * f))
        found[round(orbit.theta_amplitude / gear.theta_fp, 6)] = orbit.stable
    assert len(found) == 2 and set(found.values()) == {True, False}
    assert min(found) < amplitude / gear.theta_fp < max(found)
    below = FreePlayFlow(model, (fold - 0.3) / 3.6)
    for f in (0.96, 0.98, 1.0, 1.02):
        with pytest.raises(NoReturn):
            shoot(below, harmonic_guess(below, amplitude * f))


def test_symmetric_cycle_loses_stability_at_a_branch_point_near_the_onset(gear) -> None:
    # baseline: between the in-gap onset (10.77 km/h) and about 14.4 km/h the symmetric cycle has a real
    # multiplier beyond +1 without a fold (a symmetry-breaking branch point)
    from nlg_sim_pkg.core.affine_flow import FreePlayFlow
    from nlg_sim_pkg.core.lco_branch import lco_branches
    from nlg_sim_pkg.core.periodic_orbit import harmonic_guess, shoot

    model = GearModel(gear, torsion=Torsion.FREE_PLAY)
    branches = lco_branches(model, 13.5 / 3.6, 15.5 / 3.6, start_amplitudes=(1.035 * gear.theta_fp,), max_points=12)
    changes = [(speed * 3.6, kind) for b in branches for speed, kind in b.stability_changes()]
    assert len(changes) == 1 and "through +1" in changes[0][1] and 14.0 < changes[0][0] < 15.0
    assert all(not b.folds for b in branches if b.symmetric)
    # located, and the asymmetric cycles switched onto there: a branch of them starts at the branch point
    located = [p.speed * 3.6 for b in branches for p in b.branch_points]
    assert len(located) == 1 and abs(located[0] - changes[0][0]) < 0.2
    assert any(not b.symmetric and min(abs(o.speed * 3.6 - located[0]) for o in b.orbits) < 0.01 for b in branches)
    # fixed-speed shooting on both sides: the symmetric cycle, a real multiplier beyond +1 below only
    for speed_kmh, outside in ((changes[0][0] - 0.4, True), (changes[0][0] + 0.4, False)):
        flow = FreePlayFlow(model, speed_kmh / 3.6)
        orbit = shoot(flow, harmonic_guess(flow, 1.035 * gear.theta_fp))
        real = [m.real for m in orbit.multipliers if abs(m.imag) < 1e-12]
        assert orbit.symmetric and bool(max(real) > 1.0) == outside


def test_asymmetric_stable_cycle_near_the_onset_is_switched_onto_at_the_branch_point(analyze, gear) -> None:
    # baseline, 12.5 km/h: the symmetric cycle is unstable (a real multiplier beyond +1); a time run settles
    # on a one-sided cycle. The start amplitude sends every seed to the symmetric cycle, so only the switch at
    # its branch point (14.4 km/h) can find the asymmetric one
    result = analyze("lco-branch", "--speeds-kmh", "12.5:40", "--points", "30", "--start-amplitude", "5.5e-4",
                     "--json")
    assert result.code == 0, result.err
    data = result.json()
    at = [i for i, v in enumerate(data["speeds_kmh"]) if v == pytest.approx(12.5)]
    stable = [i for i in at if data["stable"][i]]
    assert len(stable) == 1 and not data["symmetric"][stable[0]]
    assert all(not data["stable"][i] for i in at if data["symmetric"][i])
    # no stability change is reported between a symmetric and an asymmetric point of one branch
    for i in range(1, len(data["branch"])):
        if data["branch"][i] == data["branch"][i - 1]:
            assert data["symmetric"][i] == data["symmetric"][i - 1]
    # an independent DOP853 run from a 2 theta_fp yaw start: its steady swing (the deeper side) is the cycle's
    model = GearModel(gear, torsion=Torsion.FREE_PLAY)
    z0 = np.zeros(8)
    z0[THETA] = 2 * gear.theta_fp
    t = np.linspace(0.0, 1.0, 4001)
    theta = reference_solution(model, t, lambda _t: StepInputs(speed=12.5 / 3.6), z0, rtol=1e-8,
                               atol=1e-12).state[:, THETA]
    last = theta[t >= 0.8]
    assert min(last.max(), -last.min()) < gear.theta_fp  # one-sided: one edge is not reached
    assert data["theta_amplitude"][stable[0]] == pytest.approx(np.max(np.abs(last)), rel=5e-3)


def test_unstable_cycle_at_183_kmh_separates_rest_from_the_stable_cycle(gear) -> None:
    # zeta_theta = 5 %: DOP853 runs from the unstable cycle's section point moved a little either way along its
    # unstable eigenvector: one side decays to rest, the other grows towards the 1.133 theta_fp cycle
    from nlg_sim_pkg.core.affine_flow import FreePlayFlow
    from nlg_sim_pkg.core.parameter_axis import ParameterAxis
    from nlg_sim_pkg.core.periodic_orbit import FREE, harmonic_guess, return_map, shoot

    axis = ParameterAxis(parameters.read_document(config_file("baseline.yaml")), "zeta_theta", "baseline")
    damped = axis.gear(0.05)
    model = GearModel(damped, torsion=Torsion.FREE_PLAY)
    flow = FreePlayFlow(model, 183 / 3.6)
    unstable = shoot(flow, harmonic_guess(flow, 1.05 * damped.theta_fp))
    assert not unstable.stable and unstable.theta_amplitude / damped.theta_fp == pytest.approx(1.053, rel=1e-3)
    values, vectors = np.linalg.eig(return_map(flow, unstable.start).jacobian[np.ix_(FREE, FREE)])
    k = int(np.argmax(np.abs(values)))
    assert abs(values[k].imag) < 1e-12 and values[k].real > 1
    offset = np.zeros(8)
    offset[FREE] = vectors[:, k].real
    offset *= 0.05 * np.max(np.abs(unstable.start)) / np.max(np.abs(offset))
    t = np.linspace(0.0, 0.9, 4501)
    windows = []
    for sign in (1.0, -1.0):
        theta = reference_solution(model, t, lambda _t: StepInputs(speed=183 / 3.6), unstable.start + sign * offset,
                                   rtol=1e-8, atol=1e-12).state[:, THETA] / damped.theta_fp
        windows.append([np.max(np.abs(theta[(t >= a) & (t < a + 0.1)])) for a in (0.6, 0.7, 0.8)])
    decaying, growing = sorted(windows)
    assert decaying[-1] < decaying[0] < 1.0  # inside the gap and still decaying: at rest
    assert growing[0] < growing[1] < growing[2] < 1.133 * 1.005 and growing[2] > 1.1  # onto the stable cycle


def test_no_point_budget_is_spent_crawling_onto_the_edge(gear) -> None:
    # baseline onset (10.774 km/h): the corrector's steps towards the edge shrink to 1e-8 of the speed; such
    # points add nothing and once spent the budget
    from nlg_sim_pkg.core.lco_branch import CRAWL, lco_branches

    model = GearModel(gear, torsion=Torsion.FREE_PLAY)
    branches = lco_branches(model, 10.7 / 3.6, 11.0 / 3.6, start_amplitudes=(1.01 * gear.theta_fp,), max_points=12)
    lowest = min((o for b in branches for o in b.orbits), key=lambda o: o.speed)
    assert lowest.speed * 3.6 == pytest.approx(10.7739, abs=1e-3) and lowest.theta_amplitude < 1.0001 * gear.theta_fp
    for branch in branches:
        for a, b in zip(branch.orbits[:-1], branch.orbits[1:]):
            assert abs(b.speed - a.speed) > CRAWL * b.speed or abs(b.theta_amplitude - a.theta_amplitude) > \
                CRAWL * gear.theta_fp
