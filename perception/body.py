"""The body's proportions: segment lengths and offsets as fractions of the height H.

One source for the synthetic operator (`perception.synthetic.human`), the arm
geometry read from depth (`perception.gestures`) and the trackers
(`perception.hands`). Segment ratios are Drillis and Contini's (1966); the
head-point offsets were measured on the synthetic body model.
"""

from __future__ import annotations

UPPER_ARM = 0.186  # shoulder to elbow, of H
FOREARM = 0.146  # elbow to wrist
HAND = 0.108  # wrist to finger tips
HALF_HAND = 0.054  # wrist to the hand's centre
SHOULDER_HALF_WIDTH = 0.1295  # half the shoulder width (0.259 H)
SHOULDER_HEIGHT = 0.818  # shoulder joint above the floor
HIP_HEIGHT = 0.53  # hip joint above the floor

# where a tracker sees the head: the face's surface, and the shoulders relative to it
HEAD_POINT_HEIGHT = 0.94  # the tracked head point above the floor
HEAD_TO_SHOULDER_DOWN = 0.12  # the shoulders below the head point
HEAD_TO_SHOULDER_BACK = 0.064  # and behind it (half a head)
HEAD_TO_SHOULDER_SIDE = 0.13  # and to each side (the shoulder half width, rounded)
