"""PI^alpha controller: step and ramp responses, per-axis gains, saturation, anti-windup, bad input."""
import math

import numpy as np
import pytest

from nao_fpi_controller.controller import (PAPER_GAINS, AxisGains, FractionalPIController,
                                           check_node_parameter)


def test_paper_gains_are_eq9():
    assert (PAPER_GAINS.kp, PAPER_GAINS.ki, PAPER_GAINS.alpha) == (0.9, 0.1, 0.1)


def test_step_response_is_kp_e_plus_ki_e_t_alpha_over_gamma():
    h, e = 0.1, np.array([0.1, -0.05, 0.2])
    controller = FractionalPIController(sample_time=h, memory_length=1000)
    outputs = np.array([controller.step(e).command for _ in range(201)])
    for t in (5.0, 10.0, 20.0):
        expected = PAPER_GAINS.kp * e + PAPER_GAINS.ki * e * t ** 0.1 / math.gamma(1.1)
        np.testing.assert_allclose(outputs[round(t / h)], expected, rtol=1e-3)


def test_ramp_response_is_kp_r_t_plus_ki_r_t_1_alpha_over_gamma():
    h, rate, alpha = 0.01, 0.02, 0.5
    gains = AxisGains(kp=0.9, ki=0.4, alpha=alpha)
    controller = FractionalPIController((gains,) * 3, sample_time=h, memory_length=2000)
    t = np.arange(1001) * h
    outputs = np.array([controller.step(np.full(3, rate * time)).command[0] for time in t])
    expected = 0.9 * rate * t + 0.4 * rate * t ** (1 + alpha) / math.gamma(2 + alpha)
    for time in (2.0, 5.0, 10.0):
        index = round(time / h)
        assert outputs[index] == pytest.approx(expected[index], rel=0.01)


def test_each_axis_uses_its_own_gains():
    gains = (AxisGains(1.0, 0.0, 0.5), AxisGains(0.5, 0.0, 0.5), AxisGains(0.0, 0.0, 0.5))
    output = FractionalPIController(gains).step(np.array([0.2, 0.2, 0.2]))
    np.testing.assert_allclose(output.command, [0.2, 0.1, 0.0])


def test_output_saturates_at_the_bounds_and_correction_is_unsaturated():
    controller = FractionalPIController(output_lower=[-0.1, -0.2, -0.3], output_upper=[0.1, 0.2, 0.3])
    big = controller.step(np.array([5.0, -5.0, 5.0]), feedforward=np.array([0.05, 0.0, 0.0]))
    np.testing.assert_allclose(big.command, [0.1, -0.2, 0.3])
    assert big.correction[0] > 1.0 and big.correction[1] < -1.0


def test_feedforward_passes_through_with_zero_error():
    feedforward = np.array([0.1, 0.02, -0.3])
    output = FractionalPIController().step(np.zeros(3), feedforward)
    np.testing.assert_allclose(output.command, feedforward)
    np.testing.assert_allclose(output.correction, 0.0)


def saturate_then_reverse(limit: float) -> float:
    """First output after 10 s at a large error, once the error turns small and negative (alpha = 1)."""
    gains = (AxisGains(kp=0.5, ki=1.0, alpha=1.0),) * 3
    controller = FractionalPIController(gains, sample_time=0.1, memory_length=500,
                                        output_lower=[-limit] * 3, output_upper=[limit] * 3)
    for _ in range(100):
        controller.step(np.full(3, 10.0))
    return controller.step(np.full(3, -0.2)).command[0]


def test_anti_windup_lets_the_output_leave_saturation_at_once():
    assert saturate_then_reverse(limit=1e6) > 50.0  # unsaturated: the integral did accumulate
    assert saturate_then_reverse(limit=1.0) == pytest.approx(0.5 * -0.2 + 1.0 * 0.1 * -0.2)


def test_reset_restarts_the_response():
    controller = FractionalPIController()
    first = controller.step(np.array([0.1, 0.1, 0.1])).command
    for _ in range(20):
        controller.step(np.array([0.3, -0.1, 0.2]))
    controller.reset()
    np.testing.assert_allclose(controller.step(np.array([0.1, 0.1, 0.1])).command, first)


@pytest.mark.parametrize('error', [np.zeros(2), np.array([0.0, np.nan, 0.0]), np.array([np.inf, 0, 0])])
def test_bad_error_is_rejected(error):
    with pytest.raises(ValueError, match='error'):
        FractionalPIController().step(error)


def test_bad_gains_are_rejected():
    with pytest.raises(ValueError, match='kp'):
        AxisGains(kp=-0.1, ki=0.1, alpha=0.1)
    with pytest.raises(ValueError, match='alpha'):
        AxisGains(kp=0.9, ki=0.1, alpha=2.0)
    with pytest.raises(ValueError, match='gains'):
        FractionalPIController((PAPER_GAINS,) * 2)
    with pytest.raises(ValueError, match='bounds'):
        FractionalPIController(output_lower=[0.1, -1, -1], output_upper=[1, 1, 1])


@pytest.mark.parametrize('value', [0.0, 2.0, -1.0, float('nan'), '0.5', None])
def test_node_parameter_outside_zero_two_is_refused_by_name(value):
    with pytest.raises(ValueError, match='kp_heading'):
        check_node_parameter('kp_heading', value)


def test_node_parameter_inside_zero_two_is_accepted():
    assert check_node_parameter('alpha_lateral', 0.1) == 0.1
