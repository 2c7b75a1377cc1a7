"""NAO walking limits and the benchmark entry point (no timing is asserted)."""
import numpy as np
import pytest

from nao_fpi_controller.benchmark import bench_fpi
from nao_fpi_controller.limits import NAO_WALK_LIMITS, WalkLimits


def test_limits_bracket_the_default_walking_speed():
    assert np.all(NAO_WALK_LIMITS.lower < 0.0) and np.all(NAO_WALK_LIMITS.upper > 0.0)
    assert NAO_WALK_LIMITS.clamp_walking_speed(0.1) == 0.1
    assert NAO_WALK_LIMITS.clamp_walking_speed(1.0) == NAO_WALK_LIMITS.max_forward_mps


@pytest.mark.parametrize('speed', [0.0, -0.1, float('nan')])
def test_non_positive_walking_speed_is_rejected(speed):
    with pytest.raises(ValueError, match='walking speed'):
        NAO_WALK_LIMITS.clamp_walking_speed(speed)


def test_non_positive_limit_is_rejected_by_name():
    with pytest.raises(ValueError, match='max_lateral_mps'):
        WalkLimits(max_lateral_mps=0.0)


def test_bench_reports_step_time():
    result = bench_fpi(steps=50, repeats=2)
    assert result['step_us'] > 0.0 and result['memory_length'] == 300
