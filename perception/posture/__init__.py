"""Palm or fist from a hand crop: `PostureClassifier` (the seed's SIFT bag of words + SVM,
and our shape SVM), its features, and posture folders (`palm/`, `fist/`).
"""

from perception.posture.classifier import CLASSES, METHODS, PostureClassifier
from perception.posture.features import amplitude_features, pixel_features, shape_features
from perception.posture.folders import load_posture_folder, write_posture_folder

__all__ = ["CLASSES", "METHODS", "PostureClassifier", "amplitude_features", "load_posture_folder",
           "pixel_features", "shape_features", "write_posture_folder"]
