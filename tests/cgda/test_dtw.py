import numpy as np
import pytest

from shared.cgda.dtw import (dtw_distance, dtw_independent, dtw_independent_matrix, dtw_matrix,
                             dtw_reference, euclidean_matrix)


def test_hand_computed_value():
    # cost |a_i - b_j|: rows [0 2] [1 1] [2 0]; cheapest path 0 + 1 + 0 = 1; / (3 + 2)
    assert dtw_reference([0.0, 1.0, 2.0], [0.0, 2.0]) == pytest.approx(0.2)
    assert dtw_distance(np.array([0.0, 1.0, 2.0]), np.array([0.0, 2.0])) == pytest.approx(0.2)


def test_fast_path_equals_reference_on_unequal_lengths():
    rng = np.random.default_rng(1)
    series = [np.cumsum(rng.normal(size=n)) for n in (1, 2, 7, 30, 41)]
    fast = dtw_matrix(series)
    ref = np.array([[dtw_reference(a, b) for b in series] for a in series])
    np.testing.assert_allclose(fast, ref, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(fast, fast.T)
    assert np.all(np.diag(fast) == 0)


def test_independent_sums_dimensions():
    rng = np.random.default_rng(2)
    a, b, c = rng.normal(size=(20, 3)), rng.normal(size=(25, 3)), rng.normal(size=(15, 3))
    expected = sum(dtw_reference(a[:, k], b[:, k]) for k in range(3))
    assert dtw_independent(a, b) == pytest.approx(expected, rel=1e-12)
    matrix = dtw_independent_matrix([a, b, c])
    assert matrix[0, 1] == pytest.approx(expected, rel=1e-12)
    with pytest.raises(ValueError, match="feature counts"):
        dtw_independent(a, b[:, :2])


def test_warping_forgives_a_change_of_speed():
    x = np.linspace(0, 1, 200)
    slow, fast = np.sin(np.pi * x ** 2), np.sin(np.pi * x)  # same path, different timing
    assert dtw_distance(slow, fast) < 0.02 * np.mean(np.abs(slow - fast))
    # constant gap: every cell costs 0.3, the shortest path has max(n, m) cells
    assert dtw_distance(np.full(200, 1.3), np.ones(100)) == pytest.approx(0.3 * 200 / 300)


def test_empty_series_is_an_error():
    with pytest.raises(ValueError, match="non-empty 1-D"):
        dtw_distance(np.array([]), np.array([1.0]))


def test_euclidean_matrix_time_normalizes_to_the_longest_series():
    a, b = np.array([0.0, 1.0, 2.0]), np.array([0.0, 2.0])  # b resampled to [0, 1, 2]
    c = np.array([3.0, 3.0, 3.0])
    m = euclidean_matrix([a, b, c])
    assert m[0, 1] == pytest.approx(0.0)
    assert m[0, 2] == pytest.approx(np.linalg.norm(a - c))
