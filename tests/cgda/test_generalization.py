import numpy as np
import pytest
from scipy.interpolate import Rbf

from shared.cgda.data import Demonstration, DemonstrationSet, Feature
from shared.cgda.dmf import DemonstrationSelector, FeatureSelector
from shared.cgda.generalization import Generalizer, learn
from shared.cgda.synthetic import actions, block_moving


def _ramp_set(durations, rate=25.0):
    demos = []
    for k, d in enumerate(durations):
        t = np.arange(0.0, d + 1e-9, 1.0 / rate)
        demos.append(Demonstration(t, (t / d)[:, None] * [10.0, -4.0],
                                   (Feature("a", "mm"), Feature("b", "deg")), f"ramp{k}"))
    return DemonstrationSet(demos)


def test_interval_counts_thesis_and_lab():
    durations = np.array([9.2, 10.4, 11.1])  # mean 10.23; ceil -> 10, 11, 12 -> mean 11
    assert Generalizer().n_intervals(durations) == 10
    assert Generalizer(period=2.0).n_intervals(durations) == 5
    assert Generalizer(interval_rule="lab", period=3).n_intervals(durations) == 11 // 3


def test_interval_points_are_means_of_the_point_cloud():
    demos = _ramp_set([4.0, 6.0])
    g = Generalizer().fit(demos, "ramp")
    model = g.model_
    assert len(model.times) == 5 and model.mean_duration == pytest.approx(5.0)
    inside = (g.cloud_t_ >= 0.2) & (g.cloud_t_ < 0.4)
    np.testing.assert_allclose(model.points[1], g.cloud_[inside].mean(axis=0))
    assert model.times[1] == pytest.approx(g.cloud_t_[inside].mean())
    # a ramp is reproduced by a linear RBF through its points
    np.testing.assert_allclose(model.points[:, 0], 10 * model.times, atol=1e-9)
    t = np.linspace(model.times[0], model.times[-1], 50)
    np.testing.assert_allclose(model.trajectory(t), np.column_stack([10 * t, -4 * t]), atol=1e-9)


def test_lab_rule_intervals_are_half_open():
    demos = _ramp_set([4.0, 4.04])
    thesis = Generalizer().fit(demos).model_
    lab = Generalizer(interval_rule="lab").fit(demos).model_
    # the samples at t = 1 belong to the last interval in the thesis rule only
    assert thesis.times[-1] > lab.times[-1]
    assert len(thesis.times) == len(lab.times) == 4


def test_linear_kernel_passes_through_the_points_and_stays_flat_beyond():
    model = Generalizer().fit(actions(seed=1)["CLEAN"]).model_
    np.testing.assert_allclose(model.trajectory(model.times), model.points, atol=1e-8)
    before = model.trajectory(np.array([0.0, model.times[0]]))
    np.testing.assert_allclose(before[0], before[1], atol=1e-8)


def test_lab_multiquadric_reproduces_scipy_rbf_default():
    demos = actions(seed=2)["PAINT"]
    model = Generalizer(kernel="multiquadric", degree=-1).fit(demos).model_
    t = np.linspace(0, 1, 37)
    for k in range(len(model.features)):
        legacy = Rbf(model.times, model.points[:, k])  # the lab code's call
        np.testing.assert_allclose(model.trajectory(t)[:, k], legacy(t), rtol=1e-8, atol=1e-6)


def test_bad_generalization_parameters():
    demos = _ramp_set([1.2, 1.4])
    with pytest.raises(ValueError, match="1 interval"):
        Generalizer().fit(demos)
    with pytest.raises(ValueError, match="unknown RBF kernel"):
        Generalizer(kernel="spline").fit(demos)
    with pytest.raises(ValueError, match="positive number"):
        Generalizer(period=0).fit(demos)


def test_learn_keeps_provenance():
    blocks = block_moving(seed=0)
    model, selection = learn(blocks, "blocks", DemonstrationSelector(), FeatureSelector(),
                             Generalizer(period=0.5))
    p = model.provenance
    assert p.demonstrations == blocks.sources[:8]
    assert [s for s, _ in p.discarded_demonstrations] == list(blocks.sources[8:])
    assert all(z > 0.5 for _, z in p.discarded_demonstrations)
    assert {n for n, _ in p.discarded_features} == {"x2", "y2", "x1-x2", "y1-y2"}
    assert [n for n, _ in p.feature_scores] == list(model.feature_names)
    assert p.parameters["generalization"]["period"] == 0.5
    assert p.parameters["demonstration_selection"]["filter"] == {"kind": "ZScoreFilter",
                                                                 "threshold": 0.5}
    assert model.mean_duration == pytest.approx(blocks.durations[:8].mean())
    assert len(model.times) == round(blocks.durations[:8].mean() / 0.5)
