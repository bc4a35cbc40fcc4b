"""`gesturearm bench robot|bridge`: the control tick, IK and trajectory benchmark, and the
Zenoh wire's latency and throughput; each writes JSON, markdown and its results page.
"""
