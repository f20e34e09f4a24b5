"""Several demonstrations of the reach, their spread per module, and the tolerance mapping."""

import numpy as np
import pytest

from stiffflop_learning.experiment.config import ExperimentConfig
from stiffflop_learning.experiment.studies.variability_demos import demonstration_spread
from stiffflop_learning.experiment.task import robot_limits
from stiffflop_learning.realisations import reach_realisations
from stiffflop_learning.stiffness import module_tip_spread, schedule_from_spread


def test_realisations_are_seeded_and_without_shift_or_noise_all_the_reach():
    a = reach_realisations(3, timing=0.04, noise_std=5e-4, seed=1, n_frames=20, n_points=12)
    b = reach_realisations(3, timing=0.04, noise_std=5e-4, seed=1, n_frames=20, n_points=12)
    assert a.shape == (3, 20, 12, 3) and np.array_equal(a, b)
    assert not np.array_equal(a[0], a[1])
    same = reach_realisations(2, timing=0.0, noise_std=0.0, seed=1, n_frames=20, n_points=12)
    np.testing.assert_allclose(same[0], same[1], rtol=0, atol=0)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"count": 1}, "count=1; a spread needs an integer >= 2"),
        ({"timing": 0.5}, "timing=0.5; allowed: 0 <= timing < 0.5"),
        ({"noise_std": -1.0}, "noise_std=-1.0 m; must be finite and >= 0"),
    ],
)
def test_bad_realisation_settings_name_the_value(kwargs, message):
    settings = {"count": 3, "timing": 0.04, "noise_std": 5e-4, "seed": 0, **kwargs}
    count = settings.pop("count")
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        reach_realisations(count, **settings)


def test_the_spread_of_a_module_end_is_its_variance_over_demonstrations():
    cc = np.zeros((2, 1, 1, 3))
    cc[0, 0, 0] = [0.05, 0.0, 0.0]  # straight: the end at (0, 0, L)
    cc[1, 0, 0] = [0.06, 0.0, 0.0]
    np.testing.assert_allclose(module_tip_spread(cc), [[0.005**2]], rtol=1e-12)
    bent = np.zeros((2, 1, 1, 3))
    bent[:, 0, 0] = [0.05, 0.3, np.pi / 2]  # a quarter circle: the end at r (cos a, sin a, 1)
    assert module_tip_spread(bent)[0, 0] == 0.0


def test_the_tolerance_mapping_is_stiff_within_it_and_soft_beyond_k_max_times_it():
    tol, k_max = 5e-4, 3.0
    var = np.array([0.5, 1.0, 2.0, 3.0, 6.0]) * tol**2
    v = schedule_from_spread(var, k_max, tol)
    np.testing.assert_allclose(v, [1.0, 1.0, 0.25, 0.0, 0.0])
    with pytest.raises(ValueError, match="tolerance"):
        schedule_from_spread(var, k_max, 0.0)


def test_timing_realisations_disagree_where_the_reach_moves_fast():
    config = ExperimentConfig()
    spread, cc = demonstration_spread(
        config, robot_limits(), count=4, timing=0.04, noise_std=0.0, seed=0
    )
    assert cc.shape == (4, 51, 2, 3) and spread.shape == (51, 2)
    # module 1 (proximal): the travelling bend passes it mid-movement, and it is still at first
    assert np.sqrt(spread[20, 0]) > 5 * np.sqrt(spread[5, 0])
