"""Perception: depth frames to hand states, gesture states and assembly steps.

Runtime sub-packages (what a node runs on a camera):
- `sources`: depth frames and where they come from (recorded folders, .npz stacks);
- `hands`: the front- and top-view hand trackers, the learnt candidate and centre models;
- `posture`: palm or fist from a hand crop;
- `gestures`: arm angles, the particle-filter arm tracker, the five-state classifier;
- `skeleton`: skeleton recordings, the user's gesture vocabularies and their classifier;
- `assembly`: the assembly recogniser (k-means + HMMs) and the top-view node;
- `kernels`: the numba kernels the above run;
- `models`: the one way a learnt model is stored (arrays + JSON, no pickle).
Offline: `synthetic` (the rendered operator), `training` (data sets and the default
models), `eval` (the evaluations). Runtime packages never import those three.
Modules: `pipeline` (the per-frame front-view perception), `body` (the body's
proportions), `draw` (pictures), `errors`.
"""
