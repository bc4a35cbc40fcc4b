"""Which hand is the left one: by the previous frame's hands, else by the body's side."""

from __future__ import annotations

import numpy as np

from bridge.messages import SIDES
from perception.hands.types import Hand


def assign_sides(cands: list[Hand], prev: dict[str, np.ndarray], head_p: np.ndarray,
                 right_axis: np.ndarray, assoc_max_m: float) -> tuple[dict[str, Hand], dict[str, np.ndarray]]:
    """(the hands by side, the positions to remember) for this frame's (at most two) hands.

    The assignment of `cands` to sides nearest to the previous hands `prev` (side ->
    camera-frame position [m]) wins when every hand moved at most `assoc_max_m`; else
    each hand takes the side of the body it is on (`right_axis` from the head point
    `head_p`), two on one side being split by which is farther to the right.
    """
    out = {s: Hand(s, False) for s in SIDES}
    sides: list[str] = []
    if cands and prev:
        best, best_cost = None, np.inf
        options = [("left", "right"), ("right", "left")] if len(cands) == 2 else [("left",), ("right",)]
        for opt in options:
            cost, ok = 0.0, True
            for h, s in zip(cands, opt):
                if s in prev:
                    dist = np.linalg.norm(h.p_camera - prev[s])
                    if dist > assoc_max_m:
                        ok = False
                    cost += dist
                else:
                    cost += assoc_max_m
            if ok and cost < best_cost:
                best, best_cost = opt, cost
        if best is not None:
            sides = list(best)
    if not sides:
        sides = ["right" if (h.p_camera - head_p) @ right_axis > 0 else "left" for h in cands]
        if len(sides) == 2 and sides[0] == sides[1]:
            lat = [(h.p_camera - head_p) @ right_axis for h in cands]
            sides = ["right", "left"] if lat[0] > lat[1] else ["left", "right"]
    remembered = {}
    for h, s in zip(cands, sides):
        h.side = s
        out[s] = h
        remembered[s] = h.p_camera
    return out, remembered
