"""Depth frames and their sources: `DepthFrame`, `Intrinsics`, `RecordedSource`."""

from perception.sources.frame import DepthFrame, Intrinsics, look_at
from perception.sources.recorded import SR305_CAMERA, RecordedSource

__all__ = ["SR305_CAMERA", "DepthFrame", "Intrinsics", "RecordedSource", "look_at"]
