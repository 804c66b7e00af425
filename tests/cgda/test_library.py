import json

import numpy as np
import pytest

from shared.cgda.dmf import DemonstrationSelector, FeatureSelector
from shared.cgda.generalization import Generalizer, learn
from shared.cgda.library import VERSION, ActionLibrary, LibraryError
from shared.cgda.synthetic import block_moving


@pytest.fixture(scope="module")
def model():
    return learn(block_moving(seed=0), "push", DemonstrationSelector(), FeatureSelector(),
                 Generalizer(kernel="multiquadric", degree=-1))[0]


def test_round_trip_keeps_everything(tmp_path, model):
    lib = ActionLibrary(tmp_path / "lib")
    path = lib.save(model)
    assert path.name == "push.json" and lib.names() == ["push"]
    back = lib.load("push")
    t = np.linspace(0, 1, 101)
    np.testing.assert_array_equal(back.trajectory(t), model.trajectory(t))
    assert back.features == model.features
    assert back.provenance == model.provenance
    assert (back.kernel, back.epsilon, back.degree) == (model.kernel, model.epsilon, model.degree)
    assert json.loads(path.read_text())["version"] == VERSION


def _write(tmp_path, model, mutate):
    lib = ActionLibrary(tmp_path)
    path = lib.save(model)
    data = json.loads(path.read_text())
    mutate(data)
    path.write_text(json.dumps(data))
    return lib


def test_corrupt_json_names_file_and_line(tmp_path, model):
    path = ActionLibrary(tmp_path).save(model)
    path.write_text(path.read_text()[:200])
    with pytest.raises(LibraryError, match=r"push\.json:\d+:\d+: not valid JSON"):
        ActionLibrary(tmp_path).load("push")


def test_unknown_version_is_refused(tmp_path, model):
    lib = _write(tmp_path, model, lambda d: d.update(version=99))
    with pytest.raises(LibraryError, match=r"push\.json: action format version 99 is not "
                                           r"supported; this program reads version 1"):
        lib.load_all()


@pytest.mark.parametrize("mutate, message", [
    (lambda d: d.pop("points"), r"field 'points'"),
    (lambda d: d["points"][0].pop(), r"field 'points.0': 8 values for 9 features"),
    (lambda d: d["times"].pop(), r"points \(11, 9\) do not match 10 times"),
    (lambda d: d.update(mean_duration="long"), r"field 'mean_duration'"),
    (lambda d: d["provenance"].update(durations=None), r"field 'provenance.durations'"),
    (lambda d: d.update(format="something"), r"not a CGDA action file"),
])
def test_wrong_fields_are_named(tmp_path, model, mutate, message):
    lib = _write(tmp_path, model, mutate)
    with pytest.raises(LibraryError, match=message):
        lib.load("push")


def test_names_and_missing_libraries(tmp_path, model):
    with pytest.raises(LibraryError, match="must be letters"):
        ActionLibrary(tmp_path).path("../escape")
    with pytest.raises(LibraryError, match="no such action library"):
        ActionLibrary(tmp_path / "none").load_all()
    with pytest.raises(LibraryError, match="no action 'other'"):
        ActionLibrary(tmp_path).load("other")
