"""The front and top trackers' types: settings, one tracked hand, one frame's result.

They live apart from the trackers so that the hand search, the candidate and centre
models and the trackers can all import them without importing each other.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

# bump when the hands the tracker gives change (their pixels, centroids): the default
# posture, centre and five-state models are trained on them and carry it in their names
TRACKER_VERSION = 4


@dataclass
class TrackerConfig:
    """Settings of the tracker (defaults work for a person 1-3 m from the camera)."""

    near_m: float = 0.2  # depth band [m]
    far_m: float = 3.5
    floor_z_m: float = -0.75  # [m] world height of the floor (the robot's table top is 0)
    floor_margin_m: float = 0.04  # ignore points this close to the floor
    bg_margin_m: float = 0.06  # foreground = nearer than the background by this much
    target_nodes: int = 2500  # the grid stride is the smallest giving at most this many body nodes
    cut_m: float = 0.07  # edges longer than this are cut [m] (0.10 joined an arm hanging
    # 5-10 cm behind or before the body's side to it)
    min_branch_m: float = 0.30  # an extremity this close (geodesic) to a source is not a limb
    max_extremities: int = 10  # ends of the body looked at, farthest first
    head_band_m: float = 0.15  # the head lies within this lateral distance of the body middle
    column_m: float = 0.07  # half-width of the torso-neck-head column the head's top lies on
    column_min_m: float = 0.30  # the head's part of that column is at least this tall [m]
    leg_cut_fraction: float = 0.30  # drop points below this fraction of the head height
    min_hand_px_area_m2: float = 0.0008  # hand blobs smaller than this are noise [m^2]
    likely_hand_min_m2: float = 0.002  # smaller ones (a far hand seen edge-on) come last [m^2]
    max_hand_px_area_m2: float = 0.025  # larger: a torso corner, not a hand [m^2]
    likely_hand_max_m2: float = 0.015  # larger candidates are chosen only after the others [m^2]
    facing_world: tuple[float, float, float] | None = None  # operator's facing; None: toward camera
    palm_bias_m: float = 0.014  # surface-to-centre offset of an open palm along the view ray
    assoc_max_m: float = 0.35  # previous-hand association radius
    near_margin_m: float = 0.15  # parts this much nearer than the torso are looked at by depth
    noise_sigma_1m: float = 0.005  # expected depth noise at 1 m (membership tolerance) [m]
    border_max_fraction: float = 0.04  # more of a hand's pixels on the image border: cut
    across_ray_noise_m: float = 0.01  # depth noise at a branch's range above which its shape
    # is also judged across the view ray [m] (the noise is measured on every frame)
    min_hand_log_odds: float = -6.0  # with a ranker: candidates it scores lower are no hands
    # (P < 0.25 %). On 4800 probe frames (224x171 and 320x240, 5 and 10 mm, seeds 1-2), with
    # the legs' band weighed, no hand lost against the tracker before both (4270 of 4304),
    # false hands 471 -> 118; -5 and -4.5 lose none there either (README, perception)
    min_hand_pixel_p: float = 0.3  # with a hand-pixel forest: candidates whose pixels it gives
    # less on average are no hands (`perception.hands.pixels`; chosen on real subject 4 with
    # the forest trained on subjects 1-3: 0.2-0.5 keep the same hands, docs/recordings.md)
    pixel_mode_min_mass: float = 0.0  # > 0, with a hand-pixel forest and fewer than two
    pixel_mode_min_peak: float = 0.8  # hands chosen: its modes this heavy and sure are hands too
    # (`perception.hands.pixels.mode_hands`, over every third node). Off by default: on the
    # held-out subjects 5-6, mass 4 found 0.688 -> 0.758 of their hands but false hands rose
    # 0.041 -> 0.067 a frame and the time 3.3 -> 6.4 ms p50 (on subject 4, with the forest of
    # subjects 1-3, it had been 0.617 -> 0.659 for 0.036 -> 0.050, 3.2 -> 4.6 ms)


def _read_only(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


_ZERO3, _EYE3, _NO_ROUTE = _read_only(np.zeros(3)), _read_only(np.eye(3)), _read_only(np.zeros((6, 3)))


@dataclass
class Hand:
    """One tracked hand (camera frame unless named world)."""

    side: str
    detected: bool
    # the defaults are shared read-only arrays (a hand not found is made several times a
    # frame, and five fresh arrays cost ~20 us): a found hand gets arrays of its own
    p_camera: np.ndarray = field(default_factory=lambda: _ZERO3)
    p_world: np.ndarray = field(default_factory=lambda: _ZERO3)
    R_camera: np.ndarray = field(default_factory=lambda: _EYE3)  # columns x (to fingers), y, z (normal)
    R_world: np.ndarray = field(default_factory=lambda: _EYE3)
    route: np.ndarray = field(default_factory=lambda: _NO_ROUTE)  # head->hand, world, from head
    pixels: tuple[np.ndarray, np.ndarray] = (np.zeros(0, int), np.zeros(0, int))  # (rows, cols)
    area_m2: float = 0.0
    confidence: float = 0.0
    posture: str = "unknown"
    posture_confidence: float = 0.0
    connected: bool = True  # False: found by depth in front of the torso, not at a branch end
    p_surface: np.ndarray | None = None  # centroid of the visible surface (before the offset)
    tip: np.ndarray | None = None  # the branch end the hand was grown from (camera frame)
    forearm_axis: np.ndarray | None = None  # unit vector from the hand toward the forearm
    d_head: float = -np.inf  # geodesic distance of the tip from the head [m] (branch ends)
    priority: int = 0  # 1: found in front of the torso (preferred over branch ends)
    terminal: bool = True  # False: the body goes on farther from the head (an elbow, a knuckle)
    tip_node: int = -1  # the graph node of `tip`
    leg_band: bool = False  # grown at a branch end on the legs' band (`hand_search.LEG_HALF_WIDTH`)
    pixel_p: float = float("nan")  # the hand-pixel forest's mean probability over it (not run: NaN)


@dataclass
class TrackResult:
    """Everything one frame gave."""

    hands: dict[str, Hand]
    head_world: np.ndarray | None
    body_pixels: int
    stage_ms: dict[str, float]
    person: bool  # a body was found
