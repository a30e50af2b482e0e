"""The single-parameter calibrations of the linear V_cr (core/single_calibration.py)."""

from __future__ import annotations

import pytest

from nlg_sim_pkg.core.parameters import GearParameters
from nlg_sim_pkg.core.single_calibration import first_onset, single_parameter_calibrations


def test_the_polar_inertia_window_is_found_and_each_hit_puts_the_onset_at_280_kmh(gear: GearParameters) -> None:
    # I_P: the onset falls through 280 km/h near x 19 and the gear re-stabilises by x 30 (a narrow window)
    found = single_parameter_calibrations(gear, 280.0, names=("I_P",))
    hits = {c.parameter: c for c in found if c.hits}
    assert set(hits) == {"I_P"}, found
    assert hits["I_P"].multiplier == pytest.approx(19.0, rel=0.05)
    for c in hits.values():  # verified independently of the scan: the changed gear's first onset
        onset, _ = first_onset(gear.with_changes(**{c.parameter: c.value}), 600.0, 0.25)
        assert onset == pytest.approx(280.0, abs=0.5)
    assert first_onset(gear, 600.0)[0] == 600.0  # Table 1 itself: stable to 600 km/h
