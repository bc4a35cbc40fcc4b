"""The synthetic operator, for training data and ground truth (never imported at runtime):
the body (`Operator`), the ray caster, the scene renderer (`SceneRenderer`, `Camera`), the
ToF noise model (`TofNoise`), random poses, and scripted motions (teleop session, arm
gestures, assembly gestures).
"""

from perception.synthetic.human import Anthropometry, ArmPose, BodyPose, HandTruth, Operator
from perception.synthetic.noise import TofNoise
from perception.synthetic.scene import RENDER_VERSION, RESOLUTIONS, Camera, SceneConfig, SceneRenderer
from perception.synthetic.scripts import default_operator, teleop_pose

__all__ = ["RENDER_VERSION", "RESOLUTIONS", "Anthropometry", "ArmPose", "BodyPose", "Camera", "HandTruth",
           "Operator", "SceneConfig", "SceneRenderer", "TofNoise", "default_operator", "teleop_pose"]
