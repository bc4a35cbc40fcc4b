"""Skeleton recordings and the user's gesture vocabularies: the Kinect readers, the
labelled folder format (`Recording`), `GestureModel` (train on a folder, label frames)
and the cross-person `SegmentClassifier`.
"""

from perception.skeleton.folder import Recording, read_folder, write_recording
from perception.skeleton.model import GestureModel, evaluate_folder
from perception.skeleton.recordings import JOINTS, Segment, read_msrc12, read_utkinect, skeleton_features
from perception.skeleton.segments import SegmentClassifier, cross_person

__all__ = ["JOINTS", "GestureModel", "Recording", "Segment", "SegmentClassifier", "cross_person",
           "evaluate_folder", "read_folder", "read_msrc12", "read_utkinect", "skeleton_features",
           "write_recording"]
