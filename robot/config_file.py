"""The controller's safety parameters from a TOML file (`gesturearm controller --config F`).

```toml
[safety]
stale_timeout_s = 0.15          # [s] no new target for this long: a smooth stop
min_singularity_scale = 0.05    # speed still allowed when moving away from a singularity
[safety.workspace]              # [m] world box the TCP target is clamped into
lo = [0.15, -0.75, 0.015]
hi = [0.95, 0.75, 1.10]
[safety.singularity]            # manipulability: full speed above slow, halt at halt
slow = 0.03
halt = 0.006
[proximity]                     # [m] hand to the arm's surface (speed and separation)
slow_m = 0.50
stop_m = 0.15
arm_radius_m = 0.07
v_full_mps = 0.25               # [m/s] speed allowed at slow_m (leave out: clock scaling)
[teleop]
scale = 1.0                     # TCP motion per hand motion
side = "right"
```

Every key is optional (the defaults above); an unknown key, a wrong type or a value out
of its range is an error naming the file, the key, the value and the range.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

from robot.errors import ConfigError
from robot.node import ControllerNodeConfig
from robot.safety import Workspace

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

# key -> (lowest, highest, unit); bounds are inclusive
_RANGES = {
    "safety.stale_timeout_s": (0.01, 2.0, "s"),
    "safety.min_singularity_scale": (0.0, 1.0, ""),
    "safety.singularity.slow": (1e-4, 1.0, ""),
    "safety.singularity.halt": (0.0, 1.0, ""),
    "proximity.slow_m": (0.01, 5.0, "m"),
    "proximity.stop_m": (0.0, 5.0, "m"),
    "proximity.arm_radius_m": (0.0, 0.5, "m"),
    "proximity.v_full_mps": (1e-3, 2.0, "m/s"),
    "teleop.scale": (0.01, 5.0, ""),
}
_BOX = (-3.0, 3.0)  # [m] any workspace corner
_SECTIONS = {"": {"safety", "proximity", "teleop"},
             "safety": {"stale_timeout_s", "min_singularity_scale", "workspace", "singularity"},
             "safety.workspace": {"lo", "hi"}, "safety.singularity": {"slow", "halt"},
             "proximity": {"slow_m", "stop_m", "arm_radius_m", "v_full_mps"},
             "teleop": {"scale", "side"}}


def _is_number(v) -> bool:
    return not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v)


def _number(path: Path, key: str, v) -> float:
    lo, hi, unit = _RANGES[key]
    if not _is_number(v):
        raise ConfigError(f"{path}: {key} must be a number, got {v!r}")
    if not lo <= v <= hi:
        raise ConfigError(f"{path}: {key} = {v} is out of range [{lo}, {hi}]" + (f" {unit}" if unit else ""))
    return float(v)


def _corner(path: Path, key: str, v) -> tuple[float, float, float]:
    if not isinstance(v, list) or len(v) != 3 or not all(map(_is_number, v)):
        raise ConfigError(f"{path}: {key} must be [x, y, z] in metres, got {v!r}")
    if any(not _BOX[0] <= x <= _BOX[1] for x in v):
        raise ConfigError(f"{path}: {key} = {v} is out of range [{_BOX[0]}, {_BOX[1]}] m")
    return tuple(float(x) for x in v)  # type: ignore[return-value]


def _check_keys(path: Path, data: dict, where: str = "") -> None:
    allowed = _SECTIONS[where]
    unknown = sorted(set(data) - allowed)
    if unknown:
        name = f"[{where}]" if where else "the top level"
        raise ConfigError(f"{path}: unknown key(s) in {name}: {', '.join(unknown)}; known: "
                          f"{', '.join(sorted(allowed))}")
    for k, v in data.items():
        sub = f"{where}.{k}" if where else k
        if sub in _SECTIONS:
            if not isinstance(v, dict):
                raise ConfigError(f"{path}: {sub} must be a table ([{sub}])")
            _check_keys(path, v, sub)


def load_controller_config(path: Path, base: ControllerNodeConfig | None = None) -> ControllerNodeConfig:
    """`base` (default: the defaults) with the file's settings; ConfigError names what is wrong."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except OSError as exc:
        raise ConfigError(f"cannot read controller config {path}: {exc}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path} is not valid TOML: {exc}") from exc
    return apply_controller_settings(data, path, base)


def apply_controller_settings(data: dict, path: Path, base: ControllerNodeConfig | None = None
                              ) -> ControllerNodeConfig:
    """The settings of a parsed TOML table (`[safety]`, `[proximity]`, `[teleop]`) on `base`."""
    _check_keys(path, data)
    base = base or ControllerNodeConfig()
    s, p, t = data.get("safety", {}), data.get("proximity", {}), data.get("teleop", {})
    safety = base.controller.safety
    ws, sg = s.get("workspace", {}), s.get("singularity", {})
    lo = _corner(path, "safety.workspace.lo", ws["lo"]) if "lo" in ws else safety.workspace.lo
    hi = _corner(path, "safety.workspace.hi", ws["hi"]) if "hi" in ws else safety.workspace.hi
    workspace = Workspace(lo, hi)
    if any(a >= b for a, b in zip(workspace.lo, workspace.hi, strict=True)):
        raise ConfigError(f"{path}: safety.workspace lo {list(workspace.lo)} must be below hi "
                          f"{list(workspace.hi)} on every axis")
    num = {k: _number(path, f"safety.singularity.{k}", v) for k, v in sg.items()}
    singularity = dataclasses.replace(safety.singularity, **num)
    if not singularity.halt < singularity.slow:
        raise ConfigError(f"{path}: safety.singularity halt ({singularity.halt}) must be below slow "
                          f"({singularity.slow})")
    safety = dataclasses.replace(
        safety, workspace=workspace, singularity=singularity,
        **{k: _number(path, f"safety.{k}", s[k]) for k in ("stale_timeout_s", "min_singularity_scale")
           if k in s})
    prox = {k: _number(path, f"proximity.{k}", v) for k, v in p.items()}
    try:
        proximity = dataclasses.replace(base.proximity, **prox)
    except ValueError as exc:  # ProximityConfig's own cross-checks
        raise ConfigError(f"{path}: proximity: {exc}") from exc
    teleop_kw = {}
    if "scale" in t:
        teleop_kw["scale"] = _number(path, "teleop.scale", t["scale"])
    if "side" in t:
        if t["side"] not in ("left", "right"):
            raise ConfigError(f"{path}: teleop.side must be \"left\" or \"right\", got {t['side']!r}")
        teleop_kw["side"] = t["side"]
    stale = safety.stale_timeout_s
    teleop = dataclasses.replace(base.teleop, stale_timeout_s=stale, **teleop_kw)
    return dataclasses.replace(base, controller=dataclasses.replace(base.controller, safety=safety),
                               proximity=proximity, teleop=teleop)

