"""The steering actuator (core/actuator.py) and the sensor model (nodes/gear/sensor_model.py) against
what each stage must do: delay by whole steps, the exact first-order step response, the slew rate,
saturation; seeded noise of the given sigma, quantisation, a delay line that starts full."""

import math

import numpy as np
import pytest

from nlg_sim_pkg.core.actuator import ActuatorSpec, SteeringActuator
from nlg_sim_pkg.nodes.gear.sensor_model import SensorModel, field_values
from nlg_sim_pkg.nodes.state_fields import STATE_DOUBLES

DT = 1e-3


def response(spec, commands, start=0.0):
    a = SteeringActuator(spec, DT)
    a.reset(start)
    return [a.step(c) for c in commands]


def test_every_stage_off_is_the_identity():
    commands = [0.0, 1.5, -2.25, 1e4, -3.0]
    assert ActuatorSpec().ideal and response(ActuatorSpec(), commands) == commands


def test_the_transport_delay_is_whole_steps_and_passes_the_command_exactly():
    out = response(ActuatorSpec(delay=0.0049), [10.0] * 8, start=0.0)  # rounds to 5 steps
    assert out == [0.0] * 5 + [10.0] * 3
    commands = [0.1 * k - 0.35 for k in range(20)]  # values whose differences round
    assert response(ActuatorSpec(delay=0.002), commands, start=commands[0]) == commands[:1] * 2 + commands[:-2]


def test_the_lag_follows_the_exact_first_order_step_response():
    f = 5.0  # Hz: time constant 1/(2 pi f) = 31.8 ms
    out = np.array(response(ActuatorSpec(bandwidth=f), [1.0] * 200))
    t = DT * np.arange(1, 201)
    np.testing.assert_allclose(out, 1.0 - np.exp(-2.0 * math.pi * f * t), rtol=1e-12, atol=1e-14)


def test_the_rate_limit_and_the_saturation():
    out = response(ActuatorSpec(rate_limit=2000.0, limit=7.0), [100.0] * 6)
    assert out == pytest.approx([2.0, 4.0, 6.0, 7.0, 7.0, 7.0])
    with pytest.raises(ValueError, match='non-negative'):
        SteeringActuator(ActuatorSpec(delay=-1.0), DT)


def test_field_lists_are_parsed_or_refused_in_one_line():
    assert field_values('yaw_rate=0.001, yaw_angle = 2e-4', STATE_DOUBLES, 'sensor_noise', 'sigma') == \
        {'yaw_rate': 0.001, 'yaw_angle': 2e-4}
    assert field_values('', STATE_DOUBLES, 'sensor_noise', 'sigma') == {}
    for bad, fragment in (('yaw=1', 'field=value'), ('yaw_rate=x', 'not a number'), ('yaw_rate=-1', '>= 0'),
                          ('yaw_rate', 'field=value'), ('yaw_rate=nan', 'finite')):
        with pytest.raises(ValueError, match=fragment) as info:
            field_values(bad, STATE_DOUBLES, 'sensor_noise', 'sigma')
        assert 'sensor_noise' in str(info.value) and '\n' not in str(info.value)


def test_noise_has_the_given_sigma_only_where_asked_and_repeats_with_the_seed():
    i = STATE_DOUBLES.index('yaw_rate')
    true = tuple(float(k) for k in range(len(STATE_DOUBLES)))

    def draws(seed, run_id):
        model = SensorModel(STATE_DOUBLES, {'yaw_rate': 0.01}, {}, 0, seed)
        model.restart(run_id)
        return np.array([model.sense(true) for _ in range(20000)])

    a = draws(7, 0)
    assert np.std(a[:, i] - true[i]) == pytest.approx(0.01, rel=0.03)
    assert abs(np.mean(a[:, i] - true[i])) < 4 * 0.01 / math.sqrt(20000)
    assert np.all(np.delete(a, i, axis=1) == np.delete(np.array(true), i)), 'other fields untouched'
    np.testing.assert_array_equal(a, draws(7, 0))
    assert not np.array_equal(a, draws(7, 1)), 'another run (a reset) draws other noise'


def test_quantisation_and_a_delay_line_that_starts_full():
    i = STATE_DOUBLES.index('yaw_angle')
    model = SensorModel(STATE_DOUBLES, {}, {'yaw_angle': 0.25}, 2, 1)
    assert model.active
    states = [tuple(0.1 * k + (0.3 if n == i else 0.0) for n in range(len(STATE_DOUBLES))) for k in range(6)]
    sensed = [model.sense(s) for s in states]
    # two publications late (the first value held until then), then rounded to 0.25
    expected = [states[0], states[0], states[0], states[1], states[2], states[3]]
    assert [s[i] for s in sensed] == [0.25 * round(e[i] / 0.25) for e in expected]
    assert not SensorModel(STATE_DOUBLES, {}, {}, 0, 1).active
