"""The evaluations behind `gesturearm eval`: `perception` (tracking and posture on
held-out synthetic operators), `gestures` (five-state, real Kinect skeletons, assembly),
`assembly` (online steps of the assembly task).
"""
