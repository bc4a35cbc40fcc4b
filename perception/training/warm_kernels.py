"""Compile the tracker's numba kernels before they are first needed.

numba compiles a kernel on its first call (~30 s for all of them on this 2-core
machine) and keeps the machine code in `perception/__pycache__` (`cache=True`),
so every later process loads it in milliseconds. `gesturearm models` (the first
step of `make test`) calls `compile_kernels`, so that the test workers and the
nodes they start find the cache filled instead of each compiling the same code.
Where the package folder is read-only, numba keeps it in a per-user cache, or in
$NUMBA_CACHE_DIR when that is set. A kernel calls only kernels of its own file:
numba re-validates a cached kernel against its own source file only.
"""

from __future__ import annotations

import time


def compile_kernels() -> float:
    """Track one rendered front-view frame, make the posture features of a crop and walk a
    one-leaf forest (`tree_kernels`), which calls every kernel with the argument types of
    live use (a cache hit when compiled before). Returns the seconds it took.
    """
    import numpy as np

    from perception.hands import HandTracker
    from perception.kernels.trees import NODE, forest_predict
    from perception.posture.features import shape_features
    from perception.synthetic.poses import sample_front
    from perception.synthetic.scene import SceneConfig, SceneRenderer
    from perception.training.crops import operator

    t0 = time.perf_counter()
    rng = np.random.default_rng(0)
    op = operator(0)
    s = sample_front(rng, "224x171", op)
    frame = SceneRenderer(s.camera, SceneConfig()).render(op, s.pose, rng=rng).frame
    HandTracker().update(frame)
    shape_features(np.pad(np.ones((12, 9), np.float32), 2))
    one = np.zeros(1, np.int64)
    forest_predict(np.zeros(1), np.zeros(1, NODE), one, one, np.zeros(1))  # the models' trees
    return time.perf_counter() - t0
