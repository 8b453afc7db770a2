"""Parameters of the aliquoting cycle (Figure 2) and the layout (Figure 26), shared by the sequencer and the
discrete-event simulation. SI units; the values live in config/sequencer.yaml (`sequencer: ros__parameters`)
and config/cell.yaml (`layout:`), so both consumers read the same file.
"""
from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from aliquot_planner.config import CellConfig, PayloadGeometry, repo_root

#: Latencies of the cell's software, in real seconds: the same at any time scale.
REAL_TIME_FIELDS = ("handshake_s", "motion_latency_s", "command_lead_s")
#: The gripper and tube geometry: cell.yaml `aubo.payload` (field -> PayloadGeometry key), set by with_payload,
#: never in config/sequencer.yaml (one value, one place; the zones and the vision read the same).
PAYLOAD_FIELDS = {"tube_length_m": "tube_length_m", "gripper_offset_m": "gripper_length_m",
                  "grip_below_mouth_m": "grip_below_mouth_m"}
_PAYLOAD = PayloadGeometry()


class CycleConfigError(ValueError):
    """A cycle parameter is missing, of the wrong type or out of range."""


@dataclass(frozen=True)
class CycleParams:
    """Speeds [m/s], accelerations [m/s²], dwell times [s] and offsets [m] of the cycle's operations."""

    # The delta's speeds, the tube's a and v1, dispensing and tip work come from cell.yaml `timing:` (the
    # coordinator's delay predictor reads the same section); these are the cycle's remaining choices.
    delta_fast_accel_mps2: float = 0.0          # 0 = constant speed from start to end (Eq. 31's model)
    delta_immersion_m: float = 0.003            # tip below the liquid surface when the slow descent starts
    delta_home_tip_m: tuple[float, float, float] = (0.0, 0.0, -0.72)   # tip at P_h = (0, 0, -0.57) m
    delta_home_speed_mps: float = 0.05          # to and from P_h, near the top of the workspace (large joint rates)
    delta_return_home: bool = True              # end a run with the delta at P_h (scenario home)
    aubo_free_speed_mps: float = 0.25
    aubo_free_accel_mps2: float = 0.50
    aubo_rack_lift_m: float = 0.10              # approach height above a rack position
    aubo_rack_speed_mps: float = 0.10           # vertical moves into and out of a rack
    aubo_grip_s: float = 0.3
    aubo_release_s: float = 0.3
    aubo_photo_turn_rad: float = 0.0            # the tube is turned by ± this about its axis for the camera
    aubo_photo_turn_speed_radps: float = 1.0
    aubo_base_m: tuple[float, float, float] = (-0.25, 0.0, -1.13)  # O; replaced by zones.json when present
    # cell.yaml aubo.payload (with_payload; see PAYLOAD_FIELDS)
    tube_length_m: float = _PAYLOAD.tube_length_m          # tube mouth to bottom
    gripper_offset_m: float = _PAYLOAD.gripper_length_m    # tube axis to the flange centre P, along its normal
    grip_below_mouth_m: float = _PAYLOAD.grip_below_mouth_m  # the gripper holds the tube this far below its mouth
    # Grip turns [rad]: the horizontal flange normal (flange → tube) points radially from the AUBO's base axis,
    # turned by these about the tube axis at each site (routes turn linearly between them).
    grip_turn_line_rad: float = 0.0             # photography point and red line
    grip_turn_new_rack_rad: float = 0.0
    grip_turn_spent_rack_rad: float = 0.0
    # The cell's handshakes (real seconds, not scaled by the time scale): a waiting robot hears a signal this
    # late, and a motion is reported finished this long after its planned end (driver settle + status).
    handshake_s: float = 0.0
    motion_latency_s: float = 0.0
    # Both robots' parts of a meeting in motion are sent this far ahead of their start, stamped with it (both
    # drivers start them then): the sequencer's planning, DDS and the drivers' checks fit in it (real seconds;
    # below the drivers' max_stamp_future_s).
    command_lead_s: float = 0.4
    # Scenario rule (docs/protocols.md): the delta leaves for the dosing zone only when the AUBO has left the
    # interaction line, if true; otherwise at once after withdrawal.
    dosing_waits_for_aubo: bool = False
    # The AUBO goes back to the new-tube rack only once the delta has left the dosing and tip-drop sites.
    aubo_return_waits_for_delta: bool = True
    # The AUBO takes the spent tube off the line only once the delta has reached the small tubes: leaving
    # together, the tube rises toward the rack's lift height while the tool descends to the small tubes' height,
    # and the tool passed the tube's mouth 3 mm apart (contact monitor, payload included). Off the measured
    # cycle (photograph -> delta at the small tubes); ignored when dosing_waits_for_aubo (the other order).
    aubo_leaves_after_delta: bool = True
    # Use the `dosing` scenario while the delta doses (docs/protocols.md); false runs those phases in `interaction`.
    use_dosing_scenario: bool = True

    @classmethod
    def from_mapping(cls, m: dict[str, Any]) -> CycleParams:
        """From a mapping (ros__parameters of config/sequencer.yaml); unknown keys are ignored."""
        kw = {}
        given = sorted(set(PAYLOAD_FIELDS) & set(m))
        if given:
            raise CycleConfigError(f"{', '.join(given)}: the gripper and tube geometry lives in cell.yaml "
                                   "aubo.payload, not in the sequencer's parameters")
        for f in dataclasses.fields(cls):
            if f.name in PAYLOAD_FIELDS:
                continue
            if f.name not in m:
                continue
            v = m[f.name]
            default = f.default
            if isinstance(default, bool):
                if not isinstance(v, bool):
                    raise CycleConfigError(f"{f.name}: expected true/false, got {v!r}")
            elif isinstance(default, tuple):
                if not isinstance(v, (list, tuple)) or len(v) != len(default):
                    raise CycleConfigError(f"{f.name}: expected {len(default)} numbers, got {v!r}")
                v = tuple(float(x) for x in v)
                if not all(math.isfinite(x) for x in v):
                    raise CycleConfigError(f"{f.name}: must be finite")
            else:
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
                    raise CycleConfigError(f"{f.name}: expected a finite number, got {v!r}")
                v = float(v)
                if v < 0 and not f.name.endswith("_rad"):
                    raise CycleConfigError(f"{f.name}: must be >= 0, got {v}")
            kw[f.name] = v
        p = cls(**kw)
        for name in ("delta_home_speed_mps", "aubo_free_speed_mps", "aubo_free_accel_mps2", "aubo_rack_speed_mps",
                     "aubo_photo_turn_speed_radps"):
            if getattr(p, name) <= 0:
                raise CycleConfigError(f"{name}: must be > 0")
        return p

    def with_payload(self, pg: PayloadGeometry) -> CycleParams:
        """These parameters with the gripper and tube geometry of cell.yaml aubo.payload."""
        return dataclasses.replace(self, **{f: float(getattr(pg, k)) for f, k in PAYLOAD_FIELDS.items()})

    def scaled(self, k: float) -> CycleParams:
        """The same cycle k times faster: speeds × k, accelerations × k², dwell times / k (distances kept).

        The demo's time-scale factor; applied identically to the DES and the cell.
        """
        if not (k > 0 and math.isfinite(k)):
            raise CycleConfigError(f"time scale must be > 0, got {k}")
        kw = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name in REAL_TIME_FIELDS:
                pass
            elif f.name.endswith(("_mps", "_radps")):
                v = v * k
            elif f.name.endswith("_mps2"):
                v = v * k * k
            elif f.name.endswith("_s"):
                v = v / k
            kw[f.name] = v
        return dataclasses.replace(self, **kw)

    def to_dict(self) -> dict[str, Any]:
        """Plain mapping (tuples as lists), e.g. for ROS parameter declarations (the payload fields, which
        come from cell.yaml, left out)."""
        return {f.name: (list(v) if isinstance(v := getattr(self, f.name), tuple) else v)
                for f in dataclasses.fields(self) if f.name not in PAYLOAD_FIELDS}


@dataclass(frozen=True)
class Layout:
    """Figure 26 positions in `cell` [m] (config/cell.yaml `layout:`); AUBO points are tube mouths."""

    photo_point: np.ndarray
    direction: np.ndarray
    segment_length: float
    new_rack: np.ndarray
    spent_rack: np.ndarray
    new_tips: np.ndarray
    used_tips: np.ndarray
    small_tubes: np.ndarray
    delta_approach_z: float

    @classmethod
    def from_cell(cls, cell: CellConfig) -> Layout:
        """From the `layout` section of the cell config; raises CycleConfigError when incomplete."""
        lay = cell.section("layout")

        def vec(key: str) -> np.ndarray:
            v = lay.get(key)
            if not isinstance(v, (list, tuple)) or len(v) != 3:
                raise CycleConfigError(f"layout.{key}: expected [x, y, z] in metres, got {v!r}")
            a = np.asarray(v, dtype=float)
            if not np.all(np.isfinite(a)):
                raise CycleConfigError(f"layout.{key}: must be finite")
            return a

        d = vec("interaction_direction")
        n = float(np.linalg.norm(d))
        if n < 1e-9:
            raise CycleConfigError("layout.interaction_direction must not be zero")
        try:
            seg = float(lay["interaction_segment_length_m"])
            z_app = float(lay["delta_approach_z_m"])
        except (KeyError, TypeError, ValueError) as exc:
            raise CycleConfigError(f"layout: {exc}") from None
        return cls(vec("photo_point_m"), d / n, seg, vec("new_rack_m"), vec("spent_rack_m"), vec("new_tips_m"),
                   vec("used_tips_m"), vec("small_tubes_m"), z_app)


def default_sequencer_yaml() -> Path:
    """config/sequencer.yaml of the checkout."""
    return repo_root() / "config" / "sequencer.yaml"


def load_node_params(path: str | Path | None, node: str = "sequencer") -> dict[str, Any]:
    """ros__parameters of `node` in a ROS 2 params file (empty when the node has no section)."""
    p = Path(path) if path else default_sequencer_yaml()
    try:
        data = yaml.safe_load(p.read_text()) or {}
    except FileNotFoundError as exc:
        raise CycleConfigError(f"params file not found: {p}") from exc
    sec = data.get(node) or data.get("/**") or {}
    return dict(sec.get("ros__parameters") or {})


def aubo_base_from_zones(zones_dir: str | Path, fallback: tuple[float, float, float]) -> tuple[float, float, float]:
    """The AUBO base O [m] from zones.json (placement), or fallback when the artifact is absent."""
    path = Path(zones_dir) / "zones.json"
    if not path.is_file():
        return fallback
    data = json.loads(path.read_text())
    for key in ("placement_O_m", "O_m", "aubo_base_m"):
        if key in data:
            return tuple(float(x) for x in data[key])
    place = data.get("placement") or {}
    for key in ("O_m", "O", "aubo_base_m"):
        if key in place:
            return tuple(float(x) for x in place[key])
    return fallback
