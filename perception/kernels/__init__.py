"""The numba kernels perception runs per frame, one module per subject: `graph` (the body
graph, Dijkstra, local maxima), `hand` (growing a hand from a branch tip), `image`
(foreground, components, noise), `pixels` (depth-difference features and the hand-pixel
forest), `posture` (relief fits), `trees` (boosted trees).
Compiled on first call and cached beside the code (`perception.training.warm_kernels`).
"""

from perception.kernels import graph, hand, image, pixels, posture, trees

__all__ = ["graph", "hand", "image", "pixels", "posture", "trees"]
