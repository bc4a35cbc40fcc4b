"""The labelled gesture folder: import, train, eval (CLI), and clear errors on bad folders."""

from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from perception.errors import PerceptionError
from perception.skeleton.folder import read_folder
from tests.conftest import ROOT as PROJECT_ROOT
from tests.conftest import SHARED_DATA

ROOT = str(PROJECT_ROOT)


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "scenarios.cli", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=600,
                          env={**os.environ, "PYTHONPATH": ROOT})


def _split(folder, dst, persons):
    dst.mkdir()
    rows = list(csv.reader(open(folder / "labels.csv")))
    keep = [r for r in rows[1:] if r[0].split("_p")[-1].removesuffix(".csv") in persons]
    with open(dst / "labels.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(rows[0])
        w.writerows(keep)
    for name in {r[0] for r in keep}:
        shutil.copy(folder / name, dst / name)


@pytest.mark.skipif(not (SHARED_DATA / "msrc12").is_dir(), reason="shared MSRC-12 recordings not present")
def test_import_train_and_eval_gestures_across_persons(tmp_path):
    r = _cli("import", "msrc12", str(SHARED_DATA / "msrc12"), str(tmp_path / "all"))
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["segments"] > 400
    _split(tmp_path / "all", tmp_path / "train", {f"{i:02d}" for i in range(1, 9)})
    _split(tmp_path / "all", tmp_path / "test", {"09", "10", "11", "12"})
    r = _cli("train", "gestures", "--data", str(tmp_path / "train"), "--out", str(tmp_path / "g.npz"))
    assert r.returncode == 0, r.stderr
    r = _cli("eval", "gestures", "--model", str(tmp_path / "g.npz"), "--data",
             str(tmp_path / "test"), "--json", str(tmp_path / "e.json"))
    assert r.returncode == 0, r.stderr
    res = json.loads((tmp_path / "e.json").read_text())
    assert set(res) >= {"frame_accuracy", "segment_accuracy", "per_class"}
    assert res["segment_accuracy"] >= 0.75  # continuous recognition, persons never seen
    assert set(res["per_class"]["shoot"]) == {"tp", "fp", "fn"}


def test_bad_folders_are_named_errors(tmp_path):
    with pytest.raises(PerceptionError, match="labels.csv"):
        read_folder(tmp_path)
    (tmp_path / "labels.csv").write_text("file,start_s,end_s,label\nrec.csv,1,0.5,wave\n")
    with pytest.raises(PerceptionError, match="after start_s"):
        read_folder(tmp_path)
    (tmp_path / "labels.csv").write_text("file,start_s,end_s,label\nrec.csv,0,0.5,wave\n")
    with pytest.raises(PerceptionError, match="rec.csv"):
        read_folder(tmp_path)
    (tmp_path / "rec.csv").write_text("t_s,head_x,head_y,head_z\n0,0,1.6,2\n")
    with pytest.raises(PerceptionError, match="shoulder_left"):
        read_folder(tmp_path)
    np.savez(tmp_path / "old.npz")
    old = {"kind": "gestures", "format": 1, "requires": {"features": 0}}
    (tmp_path / "old.json").write_text(json.dumps(old))
    r = _cli("eval", "gestures", "--model", str(tmp_path / "old.npz"), "--data", str(tmp_path),
             "--json", str(tmp_path / "x.json"))
    assert r.returncode == 2 and "fitted on {'features': 0}; this build computes" in r.stderr
