"""FreePlayStepper.build forms all speeds' modal tables at once: each speed's slice is its own gear's."""

from __future__ import annotations

import numpy as np

from nlg_sim_pkg.core.free_play_regions import kinds_of
from nlg_sim_pkg.core.gear_model import Y_DOT, GearModel, Torsion
from nlg_sim_pkg.core.parameters import GearParameters
from nlg_sim_pkg.core.piecewise import FreePlayStepper

SPEEDS = np.array([0.0, 10.0, 45.0, 83.3])  # m/s, standstill included


def test_the_batched_build_gives_each_speeds_own_modes(gear: GearParameters) -> None:
    model = GearModel(gear, torsion=Torsion.FREE_PLAY)
    stepper = FreePlayStepper.build(model, SPEEDS, 1, 5e-4, kernel="numpy")
    rng = np.random.default_rng(3)
    for s, speed in enumerate(SPEEDS):
        for k, kind in enumerate(kinds_of(model)):
            system = kind.first_order(float(speed))
            a, e = system.state_matrix, system.force_matrix
            values = np.linalg.eig(a)[0]
            lam = stepper.eigenvalues[s, k]
            # every eigenvalue of this speed's matrix, one of each conjugate pair, in eig's order; then padding
            expected = values[values.imag >= -1e-9 * np.maximum(1.0, np.abs(values))]
            np.testing.assert_array_equal(lam[: expected.size], expected)
            assert np.all(lam[expected.size:] == 0)
            z = rng.standard_normal(8)
            eta = stepper.to_modal[s, k] @ z
            np.testing.assert_allclose((stepper.to_state[s, k] @ eta).real, z, rtol=0, atol=1e-9 * np.abs(z).max())
            np.testing.assert_allclose((stepper.acceleration_weights[s, k] @ eta).real, (a @ z)[Y_DOT], rtol=1e-9)
            np.testing.assert_allclose(stepper.input_modal[s, k], stepper.to_modal[s, k] @ -e[:, 2], rtol=1e-12)
            np.testing.assert_allclose(stepper.force_modal[s, k], stepper.to_modal[s, k] @ e[:, 1], rtol=1e-12)
        gap_input = -kinds_of(model)[0].first_order(float(speed)).force_matrix[Y_DOT, 2]
        np.testing.assert_array_equal(stepper.input_row[s], gap_input)
