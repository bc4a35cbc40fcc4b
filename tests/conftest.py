"""Shared fixtures; every test is headless (PyBullet DIRECT) and offline."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = ROOT.parent / "shared" / "data"

# trained default models (posture) go to a project-local cache, not the user's home;
# subprocesses started by tests inherit it
os.environ.setdefault("GESTUREARM_CACHE", str(ROOT / ".pytest_cache" / "gesturearm"))


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    """`make test` distributes by xdist group (--dist loadgroup): a test module is one group
    (its module fixtures are built once, on one worker), unless a test names its own group
    (a long test split in parts that may run side by side)."""
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            item.add_marker(pytest.mark.xdist_group(item.module.__name__))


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
    from perception.datasets import tracked_crops
    from perception.posture import PostureClassifier

    crops = list(tracked_crops(list(range(5)), 16, "224x171", seed=11))
    return PostureClassifier("shape_svm").fit([c.depth for c in crops], [c.posture for c in crops])


@pytest.fixture(scope="session")
def assembly_model():
    """The default assembly classifier (rendered top-view operators; trained once, ~60 s,
    then cached under GESTUREARM_CACHE)."""
    from perception.model_cache import default_assembly_model

    return default_assembly_model()


@pytest.fixture(scope="session")
def five_state_model():
    """The default five-state classifier (trained on rendered front-view operators, ~1 min on
    2 cores, then cached under GESTUREARM_CACHE)."""
    from perception.model_cache import default_five_state_model

    return default_five_state_model()
