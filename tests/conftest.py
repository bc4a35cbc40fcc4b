"""Shared fixtures; every test is headless (PyBullet DIRECT) and offline."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = ROOT.parent / "shared" / "data"

# trained default models (posture) go to a project-local cache, not the user's home;
# subprocesses started by tests inherit it
os.environ.setdefault("GESTUREARM_CACHE", str(ROOT / ".pytest_cache" / "gesturearm"))


# seconds each group took in `pytest -n 2 --dist loadgroup --durations=25` (2 cores, the
# tree of 7fc95f5 with the shared data beside it); groups not named here are short
LONG_GROUPS = {"test_centre": 80, "test_assembly_scenario": 75, "test_assembly_policies": 70,
               "test_classifier": 65, "test_teleop_e2e": 55, "test_five_state": 55, "test_pipeline": 45,
               "test_arm_tracker": 45, "test_folder": 30, "test_recogniser": 30, "test_real": 25,
               "test_candidates": 20, "test_utdmhad": 15,
               "stress-1234": 23, "stress-1235": 17, "stress-1236": 17, "stress-1237": 17}


def _group(item) -> str:
    return item.get_closest_marker("xdist_group").args[0].rsplit(".", 1)[-1]


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    """`make test` distributes by xdist group (--dist loadgroup): a test module is one group
    (its module fixtures are built once, on one worker), unless a test names its own group
    (a long test split in parts that may run side by side). The groups go out in the order
    of their first test, so the long ones are put first: started last, one of them ran on
    one core for minutes after the other had finished."""
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(item.module.__name__))
    first = {}
    for i, item in enumerate(items):
        first.setdefault(_group(item), i)
    items.sort(key=lambda it: (-LONG_GROUPS.get(_group(it), 0), first[_group(it)]))


@pytest.fixture(scope="session")
def arm():
    from robot.model import ArmModel

    return ArmModel()


@pytest.fixture()
def world():
    from robot.sim import SimWorld

    w = SimWorld()
    yield w
    w.close()


@pytest.fixture(scope="session")
def posture_model():
    """A small shape_svm posture model trained on tracked synthetic crops (a few seconds)."""
    from perception.posture.classifier import PostureClassifier
    from perception.training.crops import tracked_crops

    crops = list(tracked_crops(list(range(5)), 16, "224x171", seed=11))
    return PostureClassifier("shape_svm").fit([c.depth for c in crops], [c.posture for c in crops])


@pytest.fixture(scope="session")
def assembly_model():
    """The default assembly classifier (rendered top-view operators; trained once, ~60 s,
    then cached under GESTUREARM_CACHE)."""
    from perception.training.defaults import default_assembly_model

    return default_assembly_model()


@pytest.fixture(scope="session")
def five_state_model():
    """The default five-state classifier (trained on rendered front-view operators, ~1 min on
    2 cores, then cached under GESTUREARM_CACHE)."""
    from perception.training.defaults import default_five_state_model

    return default_five_state_model()


def wait_until(cond, timeout_s: float = 10.0) -> bool:
    """Poll `cond()` until it is true or `timeout_s` passes (bounded waits for network tests)."""
    deadline = time.monotonic() + timeout_s
    while not cond():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.02)
    return True
