"""Assembly gestures from the top view: `AssemblyClassifier` (k-means + one discrete HMM
per gesture), the online `AssemblyRecognizer`, and `AssemblyPerception`, the node's
per-frame stage (HandStates + AssemblyStep).
"""

from perception.assembly.hmm import AssemblyClassifier, confusion
from perception.assembly.join_screw import JoinScrew
from perception.assembly.node import AssemblyOutput, AssemblyPerception
from perception.assembly.online import AssemblyRecognizer, StepEstimate

__all__ = ["AssemblyClassifier", "AssemblyOutput", "AssemblyPerception", "AssemblyRecognizer", "JoinScrew",
           "StepEstimate", "confusion"]
