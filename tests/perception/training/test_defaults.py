"""The default-model cache: processes sharing it train a model once, and bad names are refused."""

from __future__ import annotations

import multiprocessing as mp
import time
from pathlib import Path

import numpy as np
import pytest

from perception.models import StoredModel, store
from perception.training import defaults as model_cache


class _Model(StoredModel):
    """The smallest stored model: one fitted array."""

    KIND = "test"
    FORMAT = 7

    def __init__(self, size: int = 3):
        self.size = size
        self.w_ = np.arange(float(size))
        self.meta = {}

    def _is_fitted(self):
        return True

    def _to_arrays(self):
        return {"w": self.w_}

    @classmethod
    def _from_arrays(cls, arrays, header):
        m = cls(**header["params"])
        m.w_ = arrays["w"]
        return m


class _Newer(_Model):
    FORMAT = 8


def _train_slowly(log: str):
    with open(log, "a") as f:  # one line per training
        f.write("trained\n")
    time.sleep(1.0)
    return _Model()


def _get(path: str, log: str, out: str) -> None:
    obj = model_cache._load_or_train(Path(path), _Model, "test", "nothing", lambda: _train_slowly(log))
    Path(out).write_text(type(obj).__name__)


def test_two_processes_asking_for_a_missing_model_train_it_once(tmp_path):
    path, log = tmp_path / "m", tmp_path / "log.txt"
    ctx = mp.get_context("fork")
    procs = [ctx.Process(target=_get, args=(str(path), str(log), str(tmp_path / f"out{i}")))
             for i in range(2)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(60)
        assert p.exitcode == 0
    assert log.read_text().count("trained") == 1
    assert [(tmp_path / f"out{i}").read_text() for i in range(2)] == ["_Model", "_Model"]
    # a later caller loads it
    assert isinstance(model_cache._load_or_train(path, _Model, "t", "n", None), _Model)


def test_a_model_of_another_format_is_retrained(tmp_path):
    path, log = tmp_path / "m", tmp_path / "log.txt"
    _Model().save(path)
    obj = model_cache._load_or_train(path, _Newer, "t", "n", lambda: _train_slowly(str(log)))
    assert log.read_text().count("trained") == 1 and isinstance(obj, _Model)


def test_unknown_model_names_are_refused():
    with pytest.raises(ValueError, match="unknown model"):
        model_cache.warm(["posture", "nonsense"])


def test_with_an_empty_cache_every_default_model_comes_from_the_shipped_ones(tmp_path, monkeypatch,
                                                                          capsys):
    """The shipped models are this code's (file names carry the model format and render
    version: remake them with `gesturearm models --retrain --into perception/models`), and a
    fresh install loads them instead of training."""
    monkeypatch.setenv("GESTUREARM_CACHE", str(tmp_path))
    monkeypatch.delenv("GESTUREARM_SHIPPED_MODELS", raising=False)
    for name, load in model_cache.DEFAULT_MODELS.items():
        shipped = model_cache.SHIPPED_DIR / model_cache.model_file(name)
        assert store.exists(shipped), f"{shipped} is missing: remake the shipped models"
        assert load() is not None
    assert "training" not in capsys.readouterr().err
    assert model_cache.posture_model_path().parent == model_cache.SHIPPED_DIR
