import numpy as np
import pytest

from shared.cgda.data import DataError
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
