"""Shared fixtures; every test is headless (PyBullet DIRECT) and offline."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = ROOT.parent / "shared" / "data"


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
