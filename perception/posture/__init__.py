"""Palm or fist from a hand crop: `PostureClassifier` (the seed's SIFT bag of words + SVM,
our shape SVM, and HOG + SVM), its features, posture folders (`palm/`, `fist/`), and the
choice of a method by cross-validation grouped by person (`cross_validate`, `choose_method`).
"""

from perception.posture.classifier import CLASSES, METHODS, PostureClassifier
from perception.posture.features import amplitude_features, image_hog, pixel_features, shape_features
from perception.posture.folders import load_posture_folder, load_posture_folder_named, write_posture_folder
from perception.posture.selection import choose_method, cross_validate, person_groups

__all__ = ["CLASSES", "METHODS", "PostureClassifier", "amplitude_features", "choose_method", "cross_validate",
           "image_hog", "load_posture_folder", "load_posture_folder_named", "person_groups", "pixel_features",
           "shape_features", "write_posture_folder"]
