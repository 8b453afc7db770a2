"""Cell configuration (config/cell.yaml): typed geometry of both robots and the hash that ties zones to it.

Pure Python (no ROS import). Every length is in metres and every angle in radians.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

#: Sections of cell.yaml whose values change the zones; their hash is the artifact's `config_sha256`. The
#: layout is among them since the guard's dosing zone is the delta's work at the layout's sites.
ZONE_SECTIONS = ("delta", "aubo", "table", "zones", "layout")
#: Keys of `timing:` that shape the dosing zone too (the descents at the dosing sites, zones/dosing_work.py).
ZONE_TIMING_KEYS = ("tip_descent_m", "small_tube_descent_m")

DELTA_LINKS = ("upper_arm", "rod", "platform", "tool")
AUBO_LINKS = ("base", "shoulder", "upper_arm", "elbow", "forearm", "wrist1", "wrist2", "flange")


class ConfigError(ValueError):
    """A cell configuration value is missing, of the wrong type or out of range."""


def repo_root() -> Path:
    """The checkout's root (ALIQUOT_ROOT, or found upward from this file), for default config paths."""
    env = os.environ.get("ALIQUOT_ROOT")
    if env:
        return Path(env)
    here = Path(__file__).resolve()
    for parent in here.parents:
        if (parent / "config" / "cell.yaml").is_file() and (parent / "ros2_ws").is_dir():
            return parent
    return Path.cwd()


def default_cell_path() -> Path:
    """config/cell.yaml of the checkout."""
    return repo_root() / "config" / "cell.yaml"


@dataclass(frozen=True)
class DeltaGeometry:
    """GSK C4-1100 delta geometry (Fig. 4): a, c, d, e, parallelogram width h, drive limits, link radii."""

    a: float = 0.560
    c: float = 0.095
    d: float = 0.400
    e: float = 0.960
    h: float = 0.080
    joint_min: float = -1.0
    joint_max: float = 1.9
    tool_length: float = 0.150
    link_radius: dict[str, float] = field(
        default_factory=lambda: {"upper_arm": 0.045, "rod": 0.020, "platform": 0.065, "tool": 0.035}
    )
    min_link_clearance: float = 0.0


@dataclass(frozen=True)
class PayloadGeometry:
    """What the AUBO carries (cell.yaml aubo.payload): the gripper and the tube or rack it holds, as
    spherocylinders [m] fixed to the flange (kinematics/payload.py places them)."""

    gripper_length_m: float = 0.10      # flange centre P to the held tube's axis, along the flange normal
    gripper_radius_m: float = 0.020
    tube_length_m: float = 0.10         # mouth to bottom
    tube_radius_m: float = 0.0165
    grip_below_mouth_m: float = 0.05    # the gripper holds the tube this far below its mouth
    tube_bore_radius_m: float = 0.0055  # inner radius of the held tube (the dosing tip meets it inside)
    rack_length_m: float = 0.30
    rack_radius_m: float = 0.06


@dataclass(frozen=True)
class AuboGeometry:
    """AUBO-i5 geometry (Fig. 5): link lengths L0..L6 (with L3b, the elbow's lateral step), limits, radii."""

    L0: float = 0.125
    L1: float = 0.140
    L2: float = 0.430
    L3: float = 0.375
    L3b: float = 0.125
    L4: float = 0.108
    L5: float = 0.106
    L6: float = 0.102
    joint_min: tuple[float, ...] = (-3.054,) * 6
    joint_max: tuple[float, ...] = (3.054,) * 6
    delta_alpha: float = math.pi / 36
    delta_beta: float = math.pi / 36
    link_radius: dict[str, float] = field(
        default_factory=lambda: {
            "base": 0.075, "shoulder": 0.065, "upper_arm": 0.06, "elbow": 0.055,
            "forearm": 0.05, "wrist1": 0.045, "wrist2": 0.045, "flange": 0.04,
        }
    )
    payload: PayloadGeometry = field(default_factory=PayloadGeometry)


@dataclass(frozen=True)
class CellConfig:
    """The whole cell.yaml: typed robot geometry plus the raw mapping for the other sections."""

    delta: DeltaGeometry
    aubo: AuboGeometry
    raw: dict[str, Any]
    path: Path | None = None

    @property
    def sha256(self) -> str:
        """Hash of the zone-relevant sections (see ZONE_SECTIONS)."""
        return geometry_sha256(self.raw)

    def section(self, name: str) -> dict[str, Any]:
        """A raw section of cell.yaml (empty mapping when absent)."""
        return dict(self.raw.get(name) or {})


def zone_inputs(raw: dict[str, Any]) -> dict[str, Any]:
    """The part of a cell config mapping that the zones are built from (ZONE_SECTIONS, ZONE_TIMING_KEYS)."""
    subset = {k: raw.get(k) for k in ZONE_SECTIONS}
    timing = raw.get("timing") or {}
    subset["timing"] = {k: timing[k] for k in ZONE_TIMING_KEYS if k in timing}
    return subset


def geometry_sha256(raw: dict[str, Any]) -> str:
    """sha256 of the canonical JSON of the zone-relevant sections of a cell config mapping."""
    subset = zone_inputs(raw)
    blob = json.dumps(subset, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(blob.encode()).hexdigest()


def _num(sec: dict, key: str, default: float, *, positive: bool = False) -> float:
    val = sec.get(key, default)
    if isinstance(val, bool) or not isinstance(val, (int, float)):
        raise ConfigError(f"{key}: expected a number, got {val!r}")
    val = float(val)
    if not math.isfinite(val):
        raise ConfigError(f"{key}: must be finite, got {val}")
    if positive and val <= 0:
        raise ConfigError(f"{key}: must be > 0, got {val}")
    return val


def _radii(sec: dict, names: tuple[str, ...], default: dict[str, float]) -> dict[str, float]:
    given = sec.get("link_radius_m") or {}
    unknown = set(given) - set(names)
    if unknown:
        raise ConfigError(f"link_radius_m: unknown links {sorted(unknown)}; known: {list(names)}")
    out = {}
    for n in names:
        out[n] = _num(given, n, default[n])
        if out[n] < 0:
            raise ConfigError(f"link_radius_m.{n}: must be >= 0")
    return out


def delta_from_mapping(sec: dict[str, Any]) -> DeltaGeometry:
    """DeltaGeometry from the `delta` section of cell.yaml."""
    base = DeltaGeometry()
    g = DeltaGeometry(
        a=_num(sec, "base_side_a_m", base.a, positive=True),
        c=_num(sec, "platform_side_c_m", base.c, positive=True),
        d=_num(sec, "upper_arm_d_m", base.d, positive=True),
        e=_num(sec, "rod_e_m", base.e, positive=True),
        h=_num(sec, "parallelogram_width_h_m", base.h),
        joint_min=_num(sec, "joint_min_rad", base.joint_min),
        joint_max=_num(sec, "joint_max_rad", base.joint_max),
        tool_length=_num(sec, "tool_length_m", base.tool_length),
        link_radius=_radii(sec, DELTA_LINKS, base.link_radius),
        min_link_clearance=_num(sec, "min_link_clearance_m", base.min_link_clearance),
    )
    if g.joint_min >= g.joint_max:
        raise ConfigError("delta: joint_min_rad must be < joint_max_rad")
    return g


def aubo_from_mapping(sec: dict[str, Any]) -> AuboGeometry:
    """AuboGeometry from the `aubo` section of cell.yaml."""
    base = AuboGeometry()
    lengths = {k: _num(sec, f"{k}_m", getattr(base, k), positive=True)
               for k in ("L0", "L1", "L2", "L3", "L3b", "L4", "L5", "L6")}

    def six(key: str, default: tuple[float, ...]) -> tuple[float, ...]:
        val = sec.get(key, list(default))
        if not isinstance(val, (list, tuple)) or len(val) != 6:
            raise ConfigError(f"aubo.{key}: expected a list of 6 numbers")
        return tuple(_num({key: v}, key, 0.0) for v in val)

    jmin, jmax = six("joint_min_rad", base.joint_min), six("joint_max_rad", base.joint_max)
    if any(lo >= hi for lo, hi in zip(jmin, jmax, strict=True)):
        raise ConfigError("aubo: every joint_min_rad must be < joint_max_rad")
    return AuboGeometry(
        **lengths, joint_min=jmin, joint_max=jmax,
        delta_alpha=_num(sec, "delta_alpha_rad", base.delta_alpha),
        delta_beta=_num(sec, "delta_beta_rad", base.delta_beta),
        link_radius=_radii(sec, AUBO_LINKS, base.link_radius),
        payload=payload_from_mapping(sec.get("payload") or {}),
    )


def payload_from_mapping(sec: dict[str, Any]) -> PayloadGeometry:
    """PayloadGeometry from the `aubo.payload` section of cell.yaml."""
    base = PayloadGeometry()
    known = set(PayloadGeometry.__dataclass_fields__)
    unknown = set(sec) - known
    if unknown:
        raise ConfigError(f"aubo.payload: unknown keys {sorted(unknown)}; known: {sorted(known)}")
    vals = {k: _num(sec, k, getattr(base, k)) for k in known}
    for k, v in vals.items():
        if v < 0:
            raise ConfigError(f"aubo.payload.{k}: must be >= 0, got {v}")
    if vals["grip_below_mouth_m"] > vals["tube_length_m"]:
        raise ConfigError("aubo.payload: grip_below_mouth_m must not exceed tube_length_m (the grip is on the tube)")
    if vals["tube_bore_radius_m"] >= vals["tube_radius_m"]:
        raise ConfigError("aubo.payload: tube_bore_radius_m must be < tube_radius_m")
    return PayloadGeometry(**vals)


def load_cell_config(path: str | os.PathLike | None = None) -> CellConfig:
    """Read and validate cell.yaml (default: the checkout's config/cell.yaml)."""
    p = Path(path) if path is not None else default_cell_path()
    try:
        raw = yaml.safe_load(p.read_text()) or {}
    except FileNotFoundError as exc:
        raise ConfigError(f"cell config not found: {p}") from exc
    if not isinstance(raw, dict):
        raise ConfigError(f"{p}: top level must be a mapping")
    return CellConfig(
        delta=delta_from_mapping(raw.get("delta") or {}),
        aubo=aubo_from_mapping(raw.get("aubo") or {}),
        raw=raw,
        path=p,
    )
