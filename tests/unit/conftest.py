"""Fixtures of the physics-core tests (numpy only, no ROS graph)."""

from __future__ import annotations

import pytest

from nlg_sim_pkg.config_files import config_file
from nlg_sim_pkg.core import parameters
from nlg_sim_pkg.core.parameters import GearParameters


@pytest.fixture(scope="session")
def baseline() -> parameters.ParameterSet:
    return parameters.load(config_file("baseline.yaml"))


@pytest.fixture(scope="session")
def gear(baseline: parameters.ParameterSet) -> GearParameters:
    return baseline.gear
