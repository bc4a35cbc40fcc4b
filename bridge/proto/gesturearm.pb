
Å
gesturearm.protogesturearm.v1"≈
	HandState
v (Rv
stamp_ns (RstampNs
seq (Rseq
side (	Rside
detected (Rdetected
centre (Rcentre 
orientation (Rorientation
posture (	Rposture-
posture_confidence	 (RpostureConfidence/
tracking_confidence
 (RtrackingConfidence
frame_id (	RframeId"≥
GestureState
v (Rv
stamp_ns (RstampNs
seq (Rseq
side (	Rside
state (	Rstate?
scores (2'.gesturearm.v1.GestureState.ScoresEntryRscores

ray_origin (R	rayOrigin#
ray_direction (RrayDirection9
ScoresEntry
key (	Rkey
value (Rvalue:8"‘
AssemblyStep
v (Rv
stamp_ns (RstampNs
seq (Rseq
gesture (	Rgesture

step_index (R	stepIndex

confidence (R
confidence
progress (Rprogress
event (	Revent"Â

RobotState
v (Rv
stamp_ns (RstampNs
seq (Rseq
q (Rq
dq (Rdq!
tcp_position (RtcpPosition'
tcp_orientation (RtcpOrientation
gripper (Rgripper
mode	 (	Rmode
status
 (	Rstatus.
perception_stamp_ns (RperceptionStampNs

arm_points (R	armPoints

tray_parts (R	trayParts"{
RobotCommand
v (Rv
stamp_ns (RstampNs
seq (Rseq
command (	Rcommand
source (	Rsource"õ
	CellState
v (Rv
stamp_ns (RstampNs
seq (Rseq
state (	Rstate
previous (	Rprevious
why (	Rwhy
policy (	Rpolicy

step_index (R	stepIndex
cycle	 (Rcycle
event
 (Revent
reaction (	Rreaction
job (	Rjobbproto3