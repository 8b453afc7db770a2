"""Timing model of the layout (Figure 26, config/cell.yaml `layout:` and `timing:`): how long the delta's
remaining work takes, and how long an aspiration lasts. SI units (m, s, m³). Pure Python.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from aliquot_planner.config import CellConfig, ConfigError

TIP_STATES = ("fresh", "used", "none")
#: The speed profiles of `timing:`: section6 = its flat values (the paper's Section 6 model); any other name
#: = those values overlaid with `timing.profiles.<name>` (e.g. lab: the real robots' speeds of Table 2).
BASE_PROFILE = "section6"


def profile_names(sec: dict) -> tuple[str, ...]:
    """The profiles a `timing:` section offers (section6 first)."""
    return (BASE_PROFILE, *sorted((sec.get("profiles") or {}).keys()))


def active_timing(sec: dict, profile: str | None = None) -> dict:
    """The flat `timing:` values of a profile (default: the section's own `profile:` key, else section6):
    the section's keys overlaid with profiles.<name>; `profile` and `profiles` removed."""
    name = profile or sec.get("profile") or BASE_PROFILE
    flat = {k: v for k, v in sec.items() if k not in ("profile", "profiles")}
    if name == BASE_PROFILE:
        return flat
    prof = (sec.get("profiles") or {}).get(name)
    if not isinstance(prof, dict):
        raise ConfigError(f"timing: no speed profile {name!r} (have {list(profile_names(sec))})")
    return {**flat, **prof}


def _vec3(sec: dict, key: str) -> tuple[float, float, float]:
    v = sec.get(key)
    if not isinstance(v, (list, tuple)) or len(v) != 3:
        raise ConfigError(f"layout.{key}: expected [x, y, z] in metres, got {v!r}")
    out = tuple(float(x) for x in v)
    if not all(math.isfinite(x) for x in out):
        raise ConfigError(f"layout.{key}: must be finite")
    return out  # type: ignore[return-value]


def _pos(sec: dict, key: str, default: float) -> float:
    v = sec.get(key, default)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
        raise ConfigError(f"timing.{key}: expected a number > 0, got {v!r}")
    return float(v)


def _nonneg(sec: dict, key: str, default: float) -> float:
    v = sec.get(key, default)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
        raise ConfigError(f"timing.{key}: expected a number >= 0, got {v!r}")
    return float(v)


@dataclass(frozen=True)
class Timing:
    """Speeds [m/s], accelerations [m/s²], durations [s] and sites [m, `cell`] of the timing model."""

    v_free: float = 0.300
    v_approach: float = 0.090
    v_aspiration: float = 0.003
    tube_accel: float = 0.010
    tube_speed: float = 0.0375
    aspiration_margin: float = 0.002
    photo_analysis: float = 0.30
    small_tube_pitch: float = 0.020
    small_tube_descent: float = 0.030
    dispense_rate: float = 2.0e-7
    dispense_settle: float = 0.30
    tip_descent: float = 0.030
    tip_drop: float = 0.50
    tip_pick: float = 0.80
    photo_point: tuple[float, float, float] = (0.0, 0.50, -0.95)
    approach_z: float = -0.90
    new_tips: tuple[float, float, float] = (0.15, 0.45, -0.95)
    used_tips: tuple[float, float, float] = (0.45, 0.10, -0.95)
    small_tubes: tuple[float, float, float] = (0.45, -0.25, -0.95)
    extra: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def from_config(cls, cell: CellConfig, profile: str | None = None) -> Timing:
        """Read `timing:` (its speed profile, see active_timing) and `layout:` of cell.yaml (defaults are the
        values above)."""
        t, lay = active_timing(cell.section("timing"), profile), cell.section("layout")
        b = cls()
        return cls(
            v_free=_pos(t, "delta_free_speed_mps", b.v_free),
            v_approach=_pos(t, "delta_approach_speed_mps", b.v_approach),
            v_aspiration=_pos(t, "delta_aspiration_speed_mps", b.v_aspiration),
            tube_accel=_pos(t, "tube_accel_mps2", b.tube_accel),
            tube_speed=_pos(t, "tube_speed_mps", b.tube_speed),
            aspiration_margin=_nonneg(t, "aspiration_margin_m", b.aspiration_margin),
            photo_analysis=_nonneg(t, "photo_analysis_s", b.photo_analysis),
            small_tube_pitch=_nonneg(t, "small_tube_pitch_m", b.small_tube_pitch),
            small_tube_descent=_nonneg(t, "small_tube_descent_m", b.small_tube_descent),
            dispense_rate=_pos(t, "dispense_rate_m3ps", b.dispense_rate),
            dispense_settle=_nonneg(t, "dispense_settle_s", b.dispense_settle),
            tip_descent=_nonneg(t, "tip_descent_m", b.tip_descent),
            tip_drop=_nonneg(t, "tip_drop_s", b.tip_drop),
            tip_pick=_nonneg(t, "tip_pick_s", b.tip_pick),
            photo_point=_vec3(lay, "photo_point_m"),
            approach_z=float(lay.get("delta_approach_z_m", b.approach_z)),
            new_tips=_vec3(lay, "new_tips_m"),
            used_tips=_vec3(lay, "used_tips_m"),
            small_tubes=_vec3(lay, "small_tubes_m"),
        )

    def move_s(self, p, q) -> float:
        """A free move from p to q [m] at v_free [s]."""
        return math.dist(p, q) / self.v_free

    def aspiration_s(self, levels_m) -> float:
        """Segments II-IV of Fig. 27 for one tube [s]: descend the approach height, follow the liquid from the
        surface levels_m[0] down to just above the lowest boundary levels_m[-1] at v_aspiration, withdraw."""
        depth = max(float(levels_m[0]) - float(levels_m[-1]) - self.aspiration_margin, 0.0)
        approach = max(self.approach_z - self.photo_point[2], 0.0)
        return 2.0 * approach / self.v_approach + depth / self.v_aspiration

    def aliquot_s(self, volume_m3: float) -> float:
        """Dispensing one aliquot [s]: step to the next small tube, descend, dispense, settle, rise."""
        return (self.small_tube_pitch / self.v_free + 2.0 * self.small_tube_descent / self.v_approach
                + volume_m3 / self.dispense_rate + self.dispense_settle)


@dataclass(frozen=True)
class DeltaTask:
    """What the delta still has to do before it can leave the new-tips site with a fresh tip.

    position_m: where it is [m, `cell`]; aliquots_left: aliquots of the previous tube still to dispense,
    each aliquot_volume_m3 [m³]; tip: 'fresh' (ready: released from position_m), 'used' (drop it, then pick a
    new one) or 'none' (pick a new one).
    """

    position_m: tuple[float, float, float]
    aliquots_left: int = 0
    aliquot_volume_m3: float = 0.0
    tip: str = "used"

    def __post_init__(self) -> None:
        if self.tip not in TIP_STATES:
            raise ValueError(f"tip must be one of {TIP_STATES}, got {self.tip!r}")
        if len(self.position_m) != 3 or not all(math.isfinite(float(x)) for x in self.position_m):
            raise ValueError(f"position_m must be three finite numbers, got {self.position_m!r}")
        if self.aliquots_left < 0 or not math.isfinite(self.aliquot_volume_m3) or self.aliquot_volume_m3 < 0:
            raise ValueError("aliquots_left and aliquot_volume_m3 must be >= 0")
        if self.aliquots_left > 0 and self.tip != "used":
            raise ValueError(f"aliquots_left = {self.aliquots_left} needs the tip that aspirated them (tip 'used')")


def remaining(task: DeltaTask, tm: Timing) -> tuple[float, tuple[float, float, float], dict[str, float]]:
    """Model time [s] until the delta is released, the release point [m, `cell`], and the time per stage."""
    stages: dict[str, float] = {}
    if task.tip == "fresh":
        return 0.0, tuple(float(x) for x in task.position_m), stages
    p = tuple(task.position_m)
    if task.tip == "used":
        if task.aliquots_left > 0:
            stages["to_small_tubes"] = tm.move_s(p, tm.small_tubes)
            stages["dispense"] = task.aliquots_left * tm.aliquot_s(task.aliquot_volume_m3)
            p = tm.small_tubes
        stages["to_used_tips"] = tm.move_s(p, tm.used_tips)
        stages["drop_tip"] = 2.0 * tm.tip_descent / tm.v_approach + tm.tip_drop
        p = tm.used_tips
    stages["to_new_tips"] = tm.move_s(p, tm.new_tips)
    stages["pick_tip"] = 2.0 * tm.tip_descent / tm.v_approach + tm.tip_pick
    return sum(stages.values()), tm.new_tips, stages
