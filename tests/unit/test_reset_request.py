"""~/reset_to requests checked and turned into a run's start (nodes/gear/reset_request.py), without ROS."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from nlg_sim_pkg.nodes.gear.reset_request import RESET_TO_STATE, reset_start

Z = np.array([1e-3, 0.02, -4e-3, 0.01, -0.3, 0.05, 2e-3, -1e-3])  # y, theta, alpha, rates, Delta, psi


def request(z=Z, start_time=math.nan, distance=math.nan):
    return SimpleNamespace(**dict(zip(RESET_TO_STATE, z)), start_time=start_time, distance=distance)


def test_a_good_request_gives_the_state_in_the_simulators_order_the_step_and_the_distance():
    start = reset_start(request(start_time=0.5, distance=1000.0), dt=1e-3, publish_every=5, lockstep=False)
    assert np.array_equal(start.state, Z) and start.step == 500 and start.distance == 1000.0
    start = reset_start(request(), dt=1e-3, publish_every=5, lockstep=True)
    assert start.step == 0 and start.distance is None  # NaN: t = 0, the runway's own distance


@pytest.mark.parametrize('index, value, words', [(1, 0.6, ('yaw_angle', 'rad', '0.5')),
                                                 (0, math.inf, ('lateral_deflection', 'm')),
                                                 (4, 80.0, ('yaw_rate', 'rad/s', '50')),
                                                 (7, math.nan, ('tire_twist', 'rad'))])
def test_a_state_outside_the_model_is_refused_naming_field_unit_and_range(index, value, words):
    z = Z.copy()
    z[index] = value
    with pytest.raises(ValueError) as refused:
        reset_start(request(z), dt=1e-3, publish_every=1, lockstep=False)
    assert all(w in str(refused.value) for w in words), str(refused.value)


@pytest.mark.parametrize('start_time', [0.0025, -0.005, math.inf])
def test_a_start_off_the_publication_grid_or_negative_is_refused(start_time):
    with pytest.raises(ValueError, match='start_time'):
        reset_start(request(start_time=start_time), dt=1e-3, publish_every=5, lockstep=False)


def test_a_distance_is_refused_in_lockstep_and_when_negative():
    with pytest.raises(ValueError, match='lockstep'):
        reset_start(request(distance=10.0), dt=1e-3, publish_every=1, lockstep=True)
    with pytest.raises(ValueError, match='distance'):
        reset_start(request(distance=-1.0), dt=1e-3, publish_every=1, lockstep=False)
