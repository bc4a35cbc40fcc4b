"""The model files: arrays + JSON, never unpickled, and every bad file a named error."""

from __future__ import annotations

import json
import pickle

import numpy as np
import pytest

from perception.models import ModelFileError, store


class _Boom:
    """Unpickling this runs code: it writes a file (the test checks that it never does)."""

    def __init__(self, path):
        self.path = path

    def __reduce__(self):
        return (open, (self.path, "w"))


def _model(path, **header):
    arrays = {"w": np.arange(3.0)}
    store.save(path, "test", 1, arrays, meta={"trained_on": 3}, params={"k": 2}, classes=["a", "b"])
    if header:
        js = path.with_name(path.name + ".json")
        js.write_text(json.dumps(json.loads(js.read_text()) | header))


def test_a_saved_model_comes_back_with_its_arrays_and_header(tmp_path):
    _model(tmp_path / "m")
    for name in ("m", "m.npz", "m.json"):
        arrays, header = store.load(tmp_path / name, "test", 1)
        np.testing.assert_array_equal(arrays["w"], np.arange(3.0))
        assert header["params"] == {"k": 2} and header["classes"] == ["a", "b"]
        assert header["meta"] == {"trained_on": 3} and header["written_by"].startswith("gesturearm")


@pytest.mark.parametrize("header,match", [({"kind": "posture"}, "holds a 'posture' model, not a test model"),
                                          ({"format": 9}, "format 9; this build reads format 1"),
                                          ({"arrays": ["w", "v"]}, r"lacks the arrays \['v'\]")])
def test_another_kind_format_or_contents_is_refused_naming_the_file(tmp_path, header, match):
    _model(tmp_path / "m", **header)
    with pytest.raises(ModelFileError, match=match) as e:
        store.load(tmp_path / "m", "test", 1)
    assert str(tmp_path / "m") in str(e.value) and ("gesturearm" in str(e.value) or "holds" in str(e.value))


def test_missing_or_corrupt_halves_are_named(tmp_path):
    _model(tmp_path / "m")
    (tmp_path / "m.npz").write_bytes(b"not a zip")
    with pytest.raises(ModelFileError, match="m.npz is not a readable model"):
        store.load(tmp_path / "m", "test", 1)
    (tmp_path / "m.json").write_text("{broken")
    with pytest.raises(ModelFileError, match="m.json is not a readable model description"):
        store.load(tmp_path / "m", "test", 1)
    (tmp_path / "m.json").unlink()
    with pytest.raises(ModelFileError, match="m.json is missing; make a new one"):
        store.load(tmp_path / "m", "test", 1)


def test_a_pickle_is_never_unpickled(tmp_path):
    """An .npz whose array holds a pickled object, and a .joblib pickle, are refused
    without running the code they carry."""
    canary = tmp_path / "ran"
    _model(tmp_path / "m")
    bad = np.empty(1, dtype=object)
    bad[0] = _Boom(str(canary))
    np.savez(tmp_path / "m.npz", w=bad)
    with pytest.raises(ModelFileError, match="not a readable model"):
        store.load(tmp_path / "m", "test", 1)
    (tmp_path / "old.joblib").write_bytes(pickle.dumps(_Boom(str(canary))))
    with pytest.raises(ModelFileError, match="pickled models .* are not read"):
        store.load(tmp_path / "old.joblib", "test", 1)
    assert not canary.exists()


def test_arrays_of_python_objects_are_not_written(tmp_path):
    with pytest.raises(ModelFileError, match="holds Python objects"):
        store.save(tmp_path / "m", "test", 1, {"w": np.array([{}, 1], dtype=object)})
