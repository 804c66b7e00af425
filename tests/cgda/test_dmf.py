import numpy as np
import pytest

from shared.cgda.data import DataError, DataWarning
from shared.cgda.dmf import (DemonstrationSelector, FeatureSelector, Mapping, MedianMADFilter,
                             Normalization, ZScoreFilter, normalize, reduce, select)
from shared.cgda.synthetic import BLOCK_LIMITS, block_moving

BAD_FEATURES = {"x2", "y2", "x1-x2", "y1-y2"}  # thesis 7.1: depend on the green start


@pytest.fixture(scope="module")
def blocks():
    return block_moving(seed=0)


def test_block_moving_thesis_result(blocks):
    """Thesis 7.1: demonstrations 9 and 10 discarded; x2, y2, x1-x2, y1-y2 discarded."""
    result = select(blocks, DemonstrationSelector(), FeatureSelector())
    assert result.demonstrations.discarded_.tolist() == [8, 9]
    assert result.demonstrations.kept_.tolist() == list(range(8))
    assert set(result.features.discarded_) == BAD_FEATURES
    assert set(result.features.kept_) == set(BLOCK_LIMITS) - BAD_FEATURES
    assert result.selected.sources == blocks.sources[:8]
    assert result.selected.feature_names == result.features.kept_
    # the intermediate results for plots are all there and consistent
    ds = result.demonstrations
    assert ds.distance_matrix_.shape == (10, 10)
    np.testing.assert_allclose(ds.values_, ds.distance_matrix_.sum(axis=1))
    assert np.all(ds.scores_[ds.discarded_] > 0.5) and np.all(ds.scores_[ds.kept_] <= 0.5)
    assert result.features.matrices_.shape == (13, 8, 8)


@pytest.mark.parametrize("seed", [1, 2])
def test_block_moving_other_seeds(seed):
    result = select(block_moving(seed=seed), DemonstrationSelector(), FeatureSelector())
    assert result.demonstrations.discarded_.tolist() == [8, 9]
    assert set(result.features.discarded_) == BAD_FEATURES


def test_z_score_filter_is_one_sided_and_zero_for_equal_values():
    f = ZScoreFilter(alpha=0.5)
    values = np.array([1.0, 1.0, 1.0, 5.0, -3.0])
    z = f.scores(values)
    assert z[3] > 0.5 and z[4] < -0.5  # very similar signals are not outliers
    np.testing.assert_allclose(z, (values - values.mean()) / values.std(ddof=0))
    assert np.all(f.scores(np.full(4, 2.0)) == 0)


def test_median_mad_resists_masking_by_a_huge_outlier():
    values = np.array([1.0, 1.02, 0.98, 1.01, 0.99, 1.0, 3.0, 100.0])
    z = ZScoreFilter().scores(values)
    robust = MedianMADFilter().scores(values)
    assert z[6] < 0.5          # the mean and std are dragged: 3.0 slips through
    assert robust[6] > 3.5 and robust[7] > 3.5
    assert np.all(robust[:6] <= 3.5)


def test_second_pass_catches_the_masked_demonstration():
    values = np.array([1.0, 1.02, 0.98, 1.01, 0.99, 1.0, 3.0, 100.0])
    matrix = np.diag(values)  # row sums are the values
    from shared.cgda.dmf import _filter_passes
    one = _filter_passes(matrix, Mapping.SUM, ZScoreFilter(), 1)
    two = _filter_passes(matrix, Mapping.SUM, ZScoreFilter(), 2)
    assert one[-1].indices[~one[-1].kept].tolist() == [7]
    assert two[-1].indices[~two[-1].kept].tolist() == [6]
    assert len(two) == 2


def test_lab_mapping_by_grand_total_leaves_decisions_unchanged(blocks):
    thesis = DemonstrationSelector().fit(blocks)
    lab = DemonstrationSelector(mapping="total").fit(blocks)
    np.testing.assert_allclose(lab.values_ * thesis.distance_matrix_.sum(), thesis.values_)
    np.testing.assert_allclose(lab.scores_, thesis.scores_)


def test_normalizations(blocks):
    raw = [d.values for d in blocks]
    minmax = normalize(blocks, Normalization.MINMAX)
    assert all(np.allclose(v.min(axis=0), 0) and np.allclose(v.max(axis=0), 1) for v in minmax)
    std = normalize(blocks, "standardized")
    assert all(np.allclose(v.mean(axis=0), 0) and np.allclose(v.std(axis=0), 1) for v in std)
    whole = normalize(blocks, "whole")
    assert np.isclose(max(np.abs(v).max() for v in whole), 1.0)
    np.testing.assert_allclose(whole[0] * np.max([np.abs(v).max(axis=0) for v in raw], axis=0),
                               raw[0])
    physical = normalize(blocks, "physical")
    lo, hi = BLOCK_LIMITS["x1"]
    np.testing.assert_allclose(physical[0][:, 0], (raw[0][:, 0] - lo) / (hi - lo))
    assert normalize(blocks, "none")[0] is raw[0]


def test_physical_normalization_without_limits_names_the_features(blocks):
    stripped = blocks.select_features(["x1", "y1"])
    from shared.cgda.data import Demonstration, DemonstrationSet, Feature
    plain = DemonstrationSet([Demonstration(d.t, d.values, (Feature("x1"), Feature("y1")),
                                            d.source) for d in stripped])
    with pytest.raises(DataError, match=r"limits for feature\(s\) \['x1', 'y1'\]"):
        FeatureSelector(normalization="physical").fit(plain)


def test_reductions(blocks):
    columns = reduce([blocks[0].values], "columns")[0]
    rows = reduce([blocks[0].values], "rows")[0]
    assert columns.shape == (len(blocks[0].t),) and rows.shape == (13,)
    assert np.isclose(columns.sum(), rows.sum())


def test_euclidean_dissimilarity_also_finds_the_wrong_demonstrations(blocks):
    ds = DemonstrationSelector(dissimilarity="euclidean").fit(blocks)
    assert ds.discarded_.tolist() == [8, 9]


def _constant_demos(levels, features=("a", "b")):
    """Demonstrations, 2 s long, whose k-th feature sits at (k + 1) x their `levels`."""
    from shared.cgda.data import Demonstration, DemonstrationSet, Feature
    t = np.linspace(0.0, 2.0, 30)
    return DemonstrationSet([Demonstration(t, np.tile(level * np.arange(1.0, len(features) + 1), (30, 1)),
                                           tuple(map(Feature, features)), f"d{k}")
                             for k, level in enumerate(levels)])


def test_a_filter_that_would_leave_one_demonstration_keeps_back_the_best_scoring_one():
    # row sums 15.5, 10.5, 16 (x DTW's 1/2): z = +0.60, -1.41, +0.81; alpha 0.5 keeps d1 only
    demos = _constant_demos([0.0, 5.0, 10.5])
    with pytest.warns(DataWarning, match=r"demonstration selection: the filter keeps 1 of 3 \(d1\) but at "
                                         r"least 2 must remain; kept back the best-scoring d0 \(z \+0\.60\)"):
        ds = DemonstrationSelector().fit(demos)
    assert ds.kept_.tolist() == [0, 1] and ds.discarded_.tolist() == [2] and ds.kept_back_.tolist() == [0]
    assert ds.scores_[0] > 0.5                                  # the score stays what it was
    with pytest.raises(DataError, match=r"keeps 1 of 3 \(d1\) but at least 2 must remain"):
        DemonstrationSelector(strict=True).fit(demos)


def test_the_feature_selector_never_discards_every_feature(blocks):
    with pytest.warns(DataWarning, match=r"feature selection: the filter keeps 0 of 13 \(none\)"):
        fs = FeatureSelector(filter=ZScoreFilter(alpha=-5.0)).fit(blocks[:3])
    assert len(fs.kept_) == 1 and fs.kept_ == fs.kept_back_
    assert fs.kept_[0] == fs.feature_names_[int(np.argmin(fs.scores_))]


def test_z_score_filter_knows_when_it_must_discard_whatever_the_data():
    rng = np.random.default_rng(0)
    for n in (2, 3, 4, 5, 8):
        worst_best = min(ZScoreFilter().scores(rng.normal(size=n)).max() for _ in range(300))
        assert worst_best >= 1 / np.sqrt(n - 1) - 1e-9       # the bound can_keep_all rests on
    assert [ZScoreFilter(0.5).can_keep_all(n) for n in (1, 2, 3, 4, 5, 13)] == [True, False, False, False,
                                                                               True, True]
    assert MedianMADFilter().can_keep_all(3)


def test_select_skips_what_cannot_work_on_the_set_and_strict_runs_it_as_given():
    demos = _constant_demos([0.0, 5.0, 10.5, 5.5], features=("X", "Y", "Z"))
    with pytest.warns(DataWarning, match=r"with 3 features \(X, Y, Z\) the ZScoreFilter \(threshold 0\.5\) "
                                         r"would discard at least one whatever the data; skipped"):
        result = select(demos, DemonstrationSelector(), FeatureSelector())
    assert result.features is None and result.selected.feature_names == ("X", "Y", "Z")
    assert len(result.skipped) == 1 and result.demonstrations is not None
    strict = select(demos, DemonstrationSelector(strict=True), FeatureSelector(strict=True))
    assert strict.features.discarded_ == ("Z",)                 # the thesis's filter, as given
    two = demos[:2]
    with pytest.warns(DataWarning, match=r"demonstration selection needs at least 3 demonstrations to tell "
                                         r"an outlier; got 2 \(d0, d1\); skipped"):
        assert select(two, DemonstrationSelector()).selected.sources == ("d0", "d1")
    with pytest.raises(DataError, match="demonstration selection needs at least 3 demonstrations; got 2"):
        select(two, DemonstrationSelector(strict=True))
