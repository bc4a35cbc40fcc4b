"""Hands from depth: the front-view `HandTracker`, the top-view `TopViewTracker`, and the
learnt `CandidateModel` (which candidates are hands), `HandPixelModel` (which pixels are
hand: a forest on depth differences that vetoes candidates) and `CentreModel` (where a
hand's centre lies behind its visible surface). `Hand`, `TrackerConfig` and `TrackResult` are
their shared types.
"""

from perception.hands.candidates import CandidateModel
from perception.hands.centre import CentreModel, apply_surface_bias
from perception.hands.geodesic import BodyGraph, build_graph
from perception.hands.pixels import HandPixelModel
from perception.hands.top_tracker import TopViewConfig, TopViewTracker, assembly_feature
from perception.hands.tracker import HandTracker
from perception.hands.types import TRACKER_VERSION, Hand, TrackerConfig, TrackResult

__all__ = ["TRACKER_VERSION", "BodyGraph", "CandidateModel", "CentreModel", "Hand", "HandPixelModel",
           "HandTracker",
           "TopViewConfig", "TopViewTracker", "TrackResult", "TrackerConfig", "apply_surface_bias",
           "assembly_feature", "build_graph"]
