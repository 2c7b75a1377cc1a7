"""Grunwald-Letnikov short-memory fractional integral: weights, accuracy, memory, bad input."""
import math

import numpy as np
import pytest
from scipy.special import gammaln

from nao_fpi_controller.fractional import FractionalIntegrator, grunwald_letnikov_weights, integrate_signal


@pytest.mark.parametrize('alpha', [0.1, 0.5, 1.0, 1.5])
def test_recursive_weights_match_the_closed_form(alpha):
    j = np.arange(200)
    closed_form = np.exp(gammaln(j + alpha) - gammaln(alpha) - gammaln(j + 1))
    np.testing.assert_allclose(grunwald_letnikov_weights(alpha, 200), closed_form, rtol=1e-11)


@pytest.mark.parametrize('alpha', [0.1, 0.5, 0.9])
def test_unit_step_matches_t_to_the_alpha_over_gamma(alpha):
    h = 0.01
    integral = integrate_signal(np.ones(501), alpha, h)
    for t in (1.0, 2.0, 5.0):
        exact = t ** alpha / math.gamma(1.0 + alpha)
        assert integral[round(t / h)] == pytest.approx(exact, rel=0.01)


def test_unit_step_error_is_first_order_in_the_sample_time():
    alpha, t = 0.5, 2.0
    exact = t ** alpha / math.gamma(1.0 + alpha)
    coarse = abs(integrate_signal(np.ones(201), alpha, 0.01)[-1] - exact)
    fine = abs(integrate_signal(np.ones(401), alpha, 0.005)[-1] - exact)
    assert 0.4 < fine / coarse < 0.6


def test_alpha_one_is_the_ordinary_integral():
    h = 0.01
    t = np.arange(501) * h
    integral = integrate_signal(np.cos(t), 1.0, h)
    np.testing.assert_allclose(integral, h * np.cumsum(np.cos(t)), rtol=1e-12, atol=1e-12)
    assert np.max(np.abs(integral - np.sin(t))) <= h


def test_short_memory_forgets_samples_older_than_the_window():
    memory, h, alpha = 8, 0.1, 0.3
    response = integrate_signal(np.concatenate(([1.0], np.zeros(15))), alpha, h, memory)
    expected = h ** alpha * grunwald_letnikov_weights(alpha, memory)
    np.testing.assert_allclose(response[:memory], expected, rtol=1e-12)
    assert np.all(response[memory:] == 0.0)


def test_channels_with_different_orders_are_independent():
    rng = np.random.default_rng(3)
    signal = rng.normal(size=(50, 2))
    together = FractionalIntegrator([0.2, 1.3], 0.05, 20)
    combined = np.array([together.step(sample) for sample in signal])
    for channel, alpha in enumerate((0.2, 1.3)):
        np.testing.assert_allclose(combined[:, channel], integrate_signal(signal[:, channel], alpha, 0.05, 20))


def test_history_term_plus_step_gain_is_the_integral():
    integrator = FractionalIntegrator([0.4], 0.1, 10)
    for value in (1.0, -2.0, 0.5):
        integrator.push(np.array([value]))
    expected = integrator.history_term() + integrator.step_gain * 3.0
    np.testing.assert_allclose(integrator.step(np.array([3.0])), expected)


def test_reset_forgets_everything():
    integrator = FractionalIntegrator([0.5], 0.1, 10)
    for _ in range(5):
        integrator.step(np.ones(1))
    integrator.reset()
    np.testing.assert_allclose(integrator.step(np.ones(1)), integrator.step_gain)


@pytest.mark.parametrize('alpha', [0.0, 2.0, -0.5, float('nan'), float('inf')])
def test_alpha_outside_zero_two_is_rejected(alpha):
    with pytest.raises(ValueError, match='alpha'):
        FractionalIntegrator([alpha], 0.1, 10)


@pytest.mark.parametrize('kwargs, name', [
    ({'sample_time': 0.0}, 'sample_time'), ({'sample_time': float('nan')}, 'sample_time'),
    ({'memory_length': 0}, 'memory_length'), ({'memory_length': 2.5}, 'memory_length')])
def test_bad_sample_time_or_memory_is_rejected(kwargs, name):
    arguments = {'alphas': [0.5], 'sample_time': 0.1, 'memory_length': 10} | kwargs
    with pytest.raises(ValueError, match=name):
        FractionalIntegrator(**arguments)


def test_non_finite_sample_is_rejected():
    with pytest.raises(ValueError, match='sample'):
        FractionalIntegrator([0.5], 0.1, 10).step(np.array([float('nan')]))
