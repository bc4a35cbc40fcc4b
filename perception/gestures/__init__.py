"""Dynamic arm gestures: the arm-gesture seed's 4 angles (`arm_angles`, `arm_from_depth`),
the particle-filter `ArmParticleFilter`, the `BodyOrientationHMM`, the five-state
`FiveStateClassifier` (MLP + RBF feedback) and the per-frame `ArmGestures` stage.
"""

from perception.gestures.arm_angles import arm_angles, arm_angles_batch
from perception.gestures.arm_from_depth import arm_from_depth, pointing_ray
from perception.gestures.arm_gestures import ArmGesture, ArmGestures, ArmGesturesConfig
from perception.gestures.arm_tracker import ArmEstimate, ArmParticleFilter, ArmTrackerConfig
from perception.gestures.body_orientation import BodyOrientationHMM, OrientationConfig
from perception.gestures.five_state import OURS, ClassLabelFilter, FiveStateClassifier, FiveStateConfig

__all__ = ["OURS", "ArmEstimate", "ArmGesture", "ArmGestures", "ArmGesturesConfig", "ArmParticleFilter",
           "ArmTrackerConfig", "BodyOrientationHMM", "ClassLabelFilter", "FiveStateClassifier",
           "FiveStateConfig", "OrientationConfig", "arm_angles", "arm_angles_batch", "arm_from_depth",
           "pointing_ray"]
