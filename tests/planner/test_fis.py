"""The FIS of section 3.3.3: values at the corners of its universe and inside, rules as data."""
import numpy as np
import pytest

from nao_foql_planner.fis import PAPER_FIS, FuzzySystem, PiecewiseLinear


@pytest.mark.parametrize('distance, progress, expected', [
    (0.3, 0.1, 10.0),    # P and NR -> B
    (0.3, -0.1, 5.0),    # P and FR -> M
    (1.0, 0.1, 4.0),     # N and NR -> S
    (1.0, -0.1, 1.0),    # N and FR -> VS
    (0.65, 0.0, 5.0),    # every rule at 0.5: (10 + 5 + 4 + 1) / 4
    (0.3, 0.0, 7.5),     # (P, NR) and (P, FR) at 0.5
    (1.0, 0.0, 2.5),     # (N, NR) and (N, FR) at 0.5
    (0.475, 0.05, 10.0 / 1.5),  # P .75, N .25, NR .75, FR .25: (.75*10 + .25*5 + .25*4 + .25*1) / 1.5
])
def test_paper_fis_values(distance, progress, expected):
    assert PAPER_FIS.evaluate(distance, progress) == pytest.approx(expected)


def test_inputs_outside_the_universe_take_the_end_values():
    assert PAPER_FIS.evaluate(5.0, 0.5) == pytest.approx(PAPER_FIS.evaluate(1.0, 0.1))
    assert PAPER_FIS.evaluate(0.0, -1.0) == pytest.approx(PAPER_FIS.evaluate(0.3, -0.1))
    assert PAPER_FIS.evaluate(np.inf, 0.1) == pytest.approx(4.0)
    with pytest.raises(ValueError, match='NaN'):
        PAPER_FIS.evaluate(np.nan, 0.0)


def test_output_is_monotone_in_progress_and_bounded():
    distance, progress = np.meshgrid(np.linspace(0.3, 1.0, 15), np.linspace(-0.1, 0.1, 15))
    surface = PAPER_FIS.evaluate(distance, progress)
    assert surface.min() >= 1.0 and surface.max() <= 10.0
    assert np.all(np.diff(surface, axis=0) >= -1e-12)


def test_rules_and_memberships_are_data():
    flipped = FuzzySystem(distance_sets=PAPER_FIS.distance_sets, progress_sets=PAPER_FIS.progress_sets,
                          outputs={'low': 0.0, 'high': 1.0}, rules=(('P', 'NR', 'high'), ('N', 'NR', 'low'),
                                                                    ('P', 'FR', 'low'), ('N', 'FR', 'low')))
    assert flipped.evaluate(0.3, 0.1) == pytest.approx(1.0)
    assert flipped.evaluate(1.0, 0.1) == pytest.approx(0.0)


def test_bad_definitions_are_rejected():
    with pytest.raises(ValueError, match="'Z'"):
        FuzzySystem(PAPER_FIS.distance_sets, PAPER_FIS.progress_sets, PAPER_FIS.outputs, (('Z', 'NR', 'B'),))
    with pytest.raises(ValueError, match='increasing'):
        PiecewiseLinear((1.0, 0.3), (1.0, 0.0))
    with pytest.raises(ValueError, match=r'\[0, 1\]'):
        PiecewiseLinear((0.3, 1.0), (2.0, 0.0))
