"""The compiled linear sweep (core/linear_kernel.c) against the numpy reference of sweeps.py / lti.py."""

from __future__ import annotations

import numpy as np
import pytest

from nlg_sim_pkg.core import linear_kernel
from nlg_sim_pkg.core.gear_model import GearModel
from nlg_sim_pkg.core.parameters import GearParameters
from nlg_sim_pkg.core.runway import RunwayRealisation, psd_for_class
from nlg_sim_pkg.core.sweeps import FROM_REST, SettledStart, linear_peak_sweep

SPEEDS = np.array([0.0, 40.0, 110.0, 190.0, 280.0]) / 3.6


@pytest.fixture(scope="module")
def runways() -> dict[str, RunwayRealisation]:
    return {name: RunwayRealisation.from_seed(psd_for_class(name, 2.0), 0.3, seed=seed, n_components=300)
            for seed, name in ((3, "rough-uncorrelated"), (4, "smooth-correlated"))}


def test_the_kernel_is_built_and_chosen_by_default(monkeypatch: pytest.MonkeyPatch) -> None:
    # make setup compiles it (nlg_sim_pkg/setup.py); without it every linear sweep silently runs numpy
    monkeypatch.delenv(linear_kernel.ENVIRONMENT, raising=False)
    assert linear_kernel.library() is not None
    assert linear_kernel.chosen() == "compiled"


def test_an_unknown_kernel_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(linear_kernel.ENVIRONMENT, "fortran")
    with pytest.raises(ValueError, match="NLG_LINEAR_KERNEL = 'fortran'.*numpy, compiled"):
        linear_kernel.chosen()


@pytest.mark.parametrize("settling", [FROM_REST, SettledStart(ramp_in=0.25, settle=0.5)], ids=["from-rest", "settled"])
def test_compiled_and_numpy_sweeps_agree(gear: GearParameters, runways: dict, settling: SettledStart,
                                         monkeypatch: pytest.MonkeyPatch) -> None:
    # the same peaks (refined inside the steps: a coarse step makes the refinement matter) and unloaded counts
    model = GearModel(gear)
    sweeps = {}
    for kernel in linear_kernel.KERNELS:
        monkeypatch.setenv(linear_kernel.ENVIRONMENT, kernel)
        sweeps[kernel] = linear_peak_sweep(model, SPEEDS, runways, 1.2, step=2e-3, nose_load=3000.0,
                                           settling=settling)
    reference, compiled = sweeps["numpy"], sweeps["compiled"]
    assert np.all(np.isfinite(reference.peak_lateral_acceleration))
    # rounding: the recursion sums in another order; peaks near 0 (at rest) are compared to the sweep's scale
    np.testing.assert_allclose(compiled.peak_lateral_acceleration, reference.peak_lateral_acceleration, rtol=1e-9,
                               atol=1e-12 * reference.peak_lateral_acceleration.max())
    np.testing.assert_array_equal(compiled.unloaded_fraction, reference.unloaded_fraction)
    assert np.any(reference.unloaded_fraction > 0)  # the Eq. 4 count is exercised, not only zeros

