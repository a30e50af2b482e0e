"""Fold curves of free-play cycles in (speed, zeta_theta): every point has a Floquet multiplier at +1,
and at a point away from the seed, fixed-speed shooting finds the pair of cycles just above its speed
and none just below (independent of the two-parameter continuation)."""

from __future__ import annotations

import numpy as np
import pytest

from nlg_sim_pkg.config_files import config_file
from nlg_sim_pkg.core import parameters
from nlg_sim_pkg.core.affine_flow import FreePlayFlow
from nlg_sim_pkg.core.fold_curve import fold_curves
from nlg_sim_pkg.core.gear_model import GearModel, Torsion
from nlg_sim_pkg.core.parameter_axis import ParameterAxis
from nlg_sim_pkg.core.periodic_orbit import FREE, NoReturn, harmonic_guess, shoot


def test_fold_curve_points_are_folds_at_their_parameter_value() -> None:
    axis = ParameterAxis(parameters.read_document(config_file("baseline.yaml")), "zeta_theta", "baseline")

    def model_at(value: float) -> GearModel:
        return GearModel(axis.gear(value), torsion=Torsion.FREE_PLAY)

    curves = fold_curves(model_at, (290 / 3.6, 330 / 3.6), (0.0595, 0.0605), max_points=6, branch_points=30,
                         seed_values=1)
    assert len(curves) == 1
    points = curves[0].points
    assert len(points) >= 4 and all(p.unit_multiplier < 1e-8 and p.fold_kind == "fold" for p in points)
    assert max(p.value for p in points) - min(p.value for p in points) > 3e-4  # the curve spans the window
    far = max(points, key=lambda p: abs(p.value - 0.06))
    model = model_at(far.value)
    above = FreePlayFlow(model, far.speed + 0.3 / 3.6)
    found = {}
    for f in (0.96, 0.98, 1.0, 1.02):
        orbit = shoot(above, harmonic_guess(above, far.theta_amplitude * f))
        found[round(orbit.theta_amplitude, 12)] = orbit.stable
    assert len(found) == 2 and set(found.values()) == {True, False}
    below = FreePlayFlow(model, far.speed - 0.3 / 3.6)
    for f in (0.96, 0.98, 1.0, 1.02):
        with pytest.raises(NoReturn):
            shoot(below, harmonic_guess(below, far.theta_amplitude * f))


def test_fold_kind_tells_a_branch_point_from_a_fold_and_borders_are_refreshed(gear) -> None:
    # baseline: the symmetric cycle's +1 multiplier near 14.4 km/h is a branch point (no fold of the
    # symmetric cycles there: lco-branch's test shoots either side); g vanishes there all the same
    from nlg_sim_pkg.core.fold_curve import BORDER_CONDITION, _FoldSystem, _point
    from nlg_sim_pkg.core.lco_branch import branch_points, lco_branches

    model = GearModel(gear, torsion=Torsion.FREE_PLAY)
    branches = lco_branches(model, 14.0 / 3.6, 15.0 / 3.6, start_amplitudes=(1.035 * gear.theta_fp,), max_points=6)
    symmetric = next(b for b in branches if b.symmetric)
    (point,) = branch_points(model, symmetric)
    system = _FoldSystem(lambda _v: model, point, 0.0, 1.0, 1.0)
    residual, _, payload = system(system.x(point, 0.0))
    assert abs(residual[-1]) < 1e-6 and _point(payload).fold_kind == "branch point"
    # borders in J's range and orthogonal to its null vector make the bordered matrix singular: refreshed
    jacobian = system._cycle(point.start[FREE] / system.scale, point.speed, 0.0)[1]
    left, _, right = np.linalg.svd(jacobian)
    system.border_b, system.border_c = left[:, 0], right[0]
    assert np.linalg.cond(system._bordered(jacobian)) > BORDER_CONDITION
    assert system.refresh_borders(jacobian)
    assert np.linalg.cond(system._bordered(jacobian)) < BORDER_CONDITION
    assert abs(system(system.x(point, 0.0))[0][-1]) < 1e-6
