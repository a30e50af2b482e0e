"""The vertical path (core/vertical_path.py): tyre-spring against closed forms, lift-off, rigid-eq4 unchanged."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import yaml

from nlg_sim_pkg.config_files import config_file
from nlg_sim_pkg.core import parameters
from nlg_sim_pkg.core.gear_model import GearModel
from nlg_sim_pkg.core.parameters import ParameterError
from nlg_sim_pkg.core.runway import RunwayProfile, SpeedRamp, excitation, psd_for_class
from nlg_sim_pkg.core.scenario import Scenario, run
from nlg_sim_pkg.core.vertical_path import G_STANDARD, TyreSpringPath, VerticalParameters

KMH = 1 / 3.6


@pytest.fixture(scope="module")
def baseline_set() -> parameters.ParameterSet:
    return parameters.load(config_file("baseline.yaml"))


@pytest.fixture(scope="module")
def tyre_spring(baseline_set: parameters.ParameterSet) -> VerticalParameters:
    return replace(baseline_set.vertical, vertical_model="tyre-spring")


def _pole(signal: np.ndarray, dt: float) -> complex:
    """The continuous pole of a sampled damped sinusoid (2-pole Prony fit: exact for one mode)."""
    a = np.stack([signal[1:-1], signal[:-2]], axis=1)
    c1, c2 = np.linalg.lstsq(a, signal[2:], rcond=None)[0]
    z = np.roots([1.0, -c1, -c2])
    return complex(np.log(z[np.argmax(z.imag)]) / dt)


def test_wheel_hop_frequency_and_damping_equal_the_one_mass_closed_form(tyre_spring: VerticalParameters) -> None:
    # airframe held still (M_s -> infinity): the wheel on its two tyres and the oleo, one mass
    p = tyre_spring
    path = TyreSpringPath(p, sprung_mass=1e15)
    dt, bump = 1e-3, 2e-3  # a 2 mm step under both wheels (ramped over the first 1 ms), then free decay
    t = np.arange(0, 0.3, dt)
    z = np.where(t > 0, bump, 0.0)
    samples = path.advance(t, z, z)
    k = 2 * p.tyre_stiffness + p.strut_stiffness
    c = 2 * p.tyre_damping + p.strut_damping
    omega_n, zeta = math.sqrt(k / p.unsprung_mass), c / (2 * math.sqrt(k * p.unsprung_mass))
    settled = p.static_load + 2 * p.tyre_stiffness * bump * p.strut_stiffness / k  # contact force at rest on the bump
    pole = _pole((p.static_load - samples.vertical_force - settled)[5:], dt)
    assert abs(pole) == pytest.approx(omega_n, rel=1e-6)
    assert -pole.real / abs(pole) == pytest.approx(zeta, rel=1e-5)
    assert not samples.lift_off.any()


def test_two_mass_undamped_frequencies_equal_the_closed_form(tyre_spring: VerticalParameters) -> None:
    p = replace(tyre_spring, strut_damping=0.0, tyre_damping=0.0)
    path = TyreSpringPath(p)
    ms, mu, ks, kt = path.sprung_mass, p.unsprung_mass, p.strut_stiffness, 2 * p.tyre_stiffness
    # det(K - w^2 M) = 0:  ms mu w^4 - (ks mu + (ks + kt) ms) w^2 + ks kt = 0
    b = ks * mu + (ks + kt) * ms
    roots = [(b + s * math.sqrt(b * b - 4 * ms * mu * ks * kt)) / (2 * ms * mu) for s in (-1, 1)]
    expected = np.sqrt(roots)
    found = np.sort(np.abs(path.eigenvalues().imag))[::2]
    assert found == pytest.approx(expected, rel=1e-9)
    # the baseline numbers the docs quote: nose heave ~1.6 Hz, wheel hop ~27 Hz
    assert expected / (2 * math.pi) == pytest.approx([1.62, 26.9], abs=0.05)


def test_stiff_path_becomes_eq4(tyre_spring: VerticalParameters) -> None:
    # k_s, K_Zt -> large (damped well): contact force -> N + (N/g) Zdd, the magnitude of Eq. 4 (docstring: sign)
    p = replace(tyre_spring, strut_stiffness=1e8, tyre_stiffness=1e8, strut_damping=4e5, tyre_damping=4e4)
    dt, amplitude, omega = 2e-4, 0.01, 2 * math.pi * 2.0
    t = np.arange(0, 1.0, dt)
    z = amplitude * (1 - np.cos(omega * t))
    samples = TyreSpringPath(p).advance(t, z, z)
    rigid = p.static_load / G_STANDARD * amplitude * omega**2 * np.cos(omega * t)
    late = t > 0.3
    contact = p.static_load - samples.vertical_force
    assert np.max(np.abs(contact[late] - p.static_load - rigid[late])) < 0.01 * np.max(np.abs(rigid))


def test_lift_off_never_pulls_and_is_flagged(tyre_spring: VerticalParameters) -> None:
    # a 3 cm step up under the left wheel (within 1 ms), an 8 cm hole under the right one for 0.2 s: both
    # tyres bounce and leave the ground for a while, nothing pulls, and both are back in contact at the end
    p = tyre_spring
    t = np.arange(0, 1.5, 1e-3)
    left = np.where(t > 0.1, 0.03, 0.0)
    right = np.where((t > 0.5) & (t < 0.7), -0.08, 0.0)
    samples = TyreSpringPath(p).advance(t, left, right)
    assert samples.left_contact_force.min() >= 0.0 and samples.right_contact_force.min() >= 0.0
    assert samples.lift_off.any() and not samples.lift_off[-1]  # off the ground, and back at the end
    lifted = samples.lift_off
    off = (samples.left_contact_force == 0) | (samples.right_contact_force == 0)
    assert np.array_equal(lifted, off)
    assert np.all(p.static_load - samples.vertical_force >= 0.0)  # N' = contact force >= 0


def test_rough_runway_at_speed_lifts_the_wheel_but_n_prime_stays_physical(baseline_set: parameters.ParameterSet,
                                                                          tyre_spring: VerticalParameters) -> None:
    ps = baseline_set
    runway = RunwayProfile.from_seed(psd_for_class("rough-correlated", ps.runway.omega_o), ps.runway.S_y, seed=3)
    model = GearModel(ps.gear)
    scenario = Scenario(model, SpeedRamp.constant(250 * KMH), duration=0.5, dt=1e-3, runway=runway,
                        vertical=tyre_spring)
    result = run(scenario)
    assert result.lift_off_steps > 0 and result.first_lift_off_time is not None
    assert np.all(result.series["vertical_load"] >= 0.0)
    assert np.all(result.series["left_contact_force"] >= 0) and np.all(result.series["right_contact_force"] >= 0)


def test_rigid_eq4_is_todays_path_bit_for_bit(baseline_set: parameters.ParameterSet) -> None:
    ps = baseline_set
    assert ps.vertical.vertical_model == "rigid-eq4"  # the shipped default: the paper's Eq. 4
    runway = RunwayProfile.from_seed(psd_for_class("smooth-correlated", ps.runway.omega_o), ps.runway.S_y, seed=5)
    model = GearModel(ps.gear)
    common = dict(ramp=SpeedRamp.constant(200 * KMH), duration=0.2, dt=1e-3, runway=runway, nose_load=ps.runway.N_ng)
    before = run(Scenario(model, **common))
    after = run(Scenario(model, vertical=ps.vertical, **common))
    assert before.series.keys() == after.series.keys()
    for name, values in before.series.items():
        assert np.array_equal(values, after.series[name]), name
    t = before.series["time"]
    e = excitation(runway, before.series["distance"], before.series["speed"], np.zeros_like(t), ps.gear.K_alpha,
                   ps.gear.N, ps.runway.N_ng)
    assert np.array_equal(after.series["vertical_force"], e.vertical_force)


def test_vertical_section_is_validated() -> None:
    document = yaml.safe_load(config_file("baseline.yaml").read_text())
    document["vertical"]["vertical_model"] = "springy"
    with pytest.raises(ParameterError, match=r"vertical.vertical_model = 'springy' is not one of 'rigid-eq4', "
                                             r"'tyre-spring'"):
        parameters.resolve(document)
    document["vertical"]["vertical_model"] = "tyre-spring"
    document["vertical"]["unsprung_mass"] = 5000.0
    with pytest.raises(ParameterError, match=r"vertical.unsprung_mass = 5000.0 kg must be below gear.N / g"):
        parameters.resolve(document)
    del document["vertical"]["tyre_damping"]
    with pytest.raises(ParameterError, match=r"missing key vertical.tyre_damping .*N s/m"):
        parameters.resolve(document)


def test_the_damping_ratios_the_docs_quote_are_the_paths_own(tyre_spring: VerticalParameters) -> None:
    # docs/parameters.md, docs/runway.md and config/baseline.yaml quote the dampers as fractions of critical
    # of the UNCOUPLED modes (~20 % heave: the sprung mass on the oleo in series with both tyres; ~5 %: the
    # wheel on both tyres with the tyre dampers alone) and the COUPLED path's own (its eigenvalues, both tyres
    # on the ground): heave 12.5 %, wheel hop 59 % (the oleo damper above the wheel damps the hop). Review s7
    # found the docs quoting the uncoupled values as the modes' own.
    v = tyre_spring
    series = v.strut_stiffness * 2 * v.tyre_stiffness / (v.strut_stiffness + 2 * v.tyre_stiffness)
    assert v.strut_damping / (2 * math.sqrt(v.sprung_mass * series)) == pytest.approx(0.20, abs=0.01)
    assert 2 * v.tyre_damping / (2 * math.sqrt(v.unsprung_mass * 2 * v.tyre_stiffness)) == pytest.approx(0.05, abs=0.01)
    poles = TyreSpringPath(v).eigenvalues()
    poles = sorted(poles[poles.imag > 0], key=abs)
    heave, hop = (-p.real / abs(p) for p in poles)
    assert heave == pytest.approx(0.125, abs=0.001)
    assert hop == pytest.approx(0.59, abs=0.005)
