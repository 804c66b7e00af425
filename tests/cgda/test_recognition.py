import numpy as np
import pytest

from shared.cgda.data import DataError
from shared.cgda.generalization import Generalizer
from shared.cgda.recognition import cost, cost_matrix, rank
from shared.cgda.synthetic import ACTIONS, actions


@pytest.fixture(scope="module")
def library():
    sets = actions(seed=0)
    models = [Generalizer().fit(s[:6], name).model_ for name, s in sets.items()]
    queries = [s[6] for s in sets.values()]
    return models, queries


def test_every_query_is_its_own_action_by_an_order_of_magnitude(library):
    """Table 7.2: 6 repetitions generalize, the 7th is recognized, >= 10x cheaper."""
    models, queries = library
    matrix = cost_matrix(queries, models, "dtw")
    assert matrix.shape == (4, 4)
    assert np.all(matrix.argmin(axis=1) == np.arange(4))
    others = np.where(np.eye(4, dtype=bool), np.inf, matrix)
    assert np.all(others.min(axis=1) >= 10 * np.diag(matrix))


def test_euclidean_recognizes_every_query(library):
    models, queries = library
    matrix = cost_matrix(queries, models, "euclidean")
    assert np.all(matrix.argmin(axis=1) == np.arange(4))


def test_rank_orders_by_cost(library):
    models, queries = library
    ranking = rank(queries[2], models)
    assert ranking[0].action == list(ACTIONS)[2]
    assert [r.cost for r in ranking] == sorted(r.cost for r in ranking)
    assert ranking[0].cost == pytest.approx(cost(queries[2], models[2]))


def test_query_without_the_models_features_names_the_query(library):
    models, queries = library
    partial = queries[0].select(["X", "Y"])
    with pytest.raises(DataError, match=r"synthetic:move/7: lacks feature\(s\) \['Z'"):
        rank(partial, models)
