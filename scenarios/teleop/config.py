"""The settings of a teleop run (`TeleopRunConfig`, from TOML) and the controller's teleop
settings they give.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

from bridge.errors import GesturearmError
from robot.teleop import TeleopConfig
from scenarios.teleop import script

POINT_TOLERANCE_M = 0.10  # [m] the TCP over the pointed spot: about a hand's width


@dataclass
class TeleopRunConfig:
    """Settings of a teleop run (all may come from a TOML file)."""

    duration_s: float = script.DURATION_S
    fps: float = 30.0
    resolution: str = "224x171"
    noise_mm: float = 5.0
    scale: float = 0.5  # TCP motion per hand motion (the arm's dexterous range is smaller than a reach)
    seed: int = 0
    filter_min_cutoff_hz: float = 1.0  # One Euro filter on the hand centre (0: off)
    filter_beta: float = 4.0
    hello_action: str = "home"  # or "acknowledge"
    engage_frames: int = 6  # open palms held ...
    engage_dwell_m: float = 0.03  # ... within this of their mean to engage (0: frame to frame only)
    # the controller's [safety] and [proximity] tables (robot/config_file.py), as in the file
    controller_settings: dict = field(default_factory=dict)
    source: str = "defaults"  # the file they came from

    def __post_init__(self) -> None:
        if self.hello_action not in ("home", "acknowledge"):
            raise GesturearmError(f"hello_action must be 'home' or 'acknowledge', got "
                                  f"{self.hello_action!r}")
        if self.filter_min_cutoff_hz < 0 or self.filter_beta < 0:
            raise GesturearmError("filter_min_cutoff_hz and filter_beta must be >= 0")

    @classmethod
    def from_toml(cls, path: Path) -> TeleopRunConfig:
        """Settings from a TOML file (keys: TeleopRunConfig fields)."""
        try:
            data = tomllib.loads(Path(path).read_text())
        except (OSError, tomllib.TOMLDecodeError) as exc:
            raise GesturearmError(f"cannot read teleop config {path}: {exc}") from exc
        controller = {k: data.pop(k) for k in ("safety", "proximity") if k in data}
        known = {f.name for f in fields(cls)} - {"controller_settings", "source"}
        unknown = sorted(set(data) - known)
        if unknown:
            raise GesturearmError(f"{path}: unknown setting(s) {', '.join(unknown)}; "
                                  f"known: {', '.join(sorted(known))}, [safety], [proximity]")
        cfg = cls(**data, controller_settings=controller, source=str(path))
        controller_node_config(cfg)  # a bad [safety] or [proximity] fails here, named
        return cfg


def controller_node_config(cfg: TeleopRunConfig):
    """The controller node's settings of a run: its teleop policy and the file's tables."""
    from robot.config_file import apply_controller_settings
    from robot.node import ControllerNodeConfig

    base = ControllerNodeConfig(teleop=controller_teleop_config(cfg))
    if not cfg.controller_settings:
        return base
    return apply_controller_settings(cfg.controller_settings, Path(cfg.source), base)


def controller_teleop_config(cfg: TeleopRunConfig) -> TeleopConfig:
    """The controller node's teleop policy settings of a run."""
    return TeleopConfig(scale=cfg.scale, filter_min_cutoff_hz=cfg.filter_min_cutoff_hz,
                        filter_beta=cfg.filter_beta, hello_action=cfg.hello_action,
                        engage_frames=cfg.engage_frames, engage_dwell_m=cfg.engage_dwell_m)
