"""Checks before anything moves on real hardware (`aliquot preflight`): each says OK, WARN or FAIL and why.

The planner checks the zones artifact against cell.yaml and the layout's sites against both robots' reach.
The drivers add their own checks (register map, serial device; controller, login) through the entry-point
group `aliquot.preflight`: each entry is a function(settings) -> list[Check], so the planner never imports a
driver (the dependencies run one way). Settings are the drivers' parameters as the real cell starts them:
config/<driver>.yaml overlaid with config/hardware/<driver>.yaml.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any

import numpy as np
import yaml

OK, WARN, FAIL = "OK", "WARN", "FAIL"
GROUP = "aliquot.preflight"
DRIVERS = ("delta_driver", "aubo_driver")


@dataclass(frozen=True)
class Check:
    """One finding: name (what was checked), level OK|WARN|FAIL, what was found, and what to do (hint)."""

    name: str
    level: str
    message: str
    hint: str = ""

    def __post_init__(self) -> None:
        if self.level not in (OK, WARN, FAIL):
            raise ValueError(f"level must be OK, WARN or FAIL, got {self.level!r}")

    def line(self) -> str:
        return f"{self.level:<4} {self.name}: {self.message}" + (f"\n     -> {self.hint}" if self.hint else "")


@dataclass(frozen=True)
class Settings:
    """What the checks read: the checkout's config dir, the hardware overlay dir, each driver's parameters."""

    config_dir: Path
    hardware_dir: Path
    params: dict[str, dict[str, Any]]

    def resolve(self, path: str) -> Path:
        """A config path as the nodes resolve it: relative paths from the checkout root."""
        p = Path(path).expanduser()
        return p if p.is_absolute() else self.config_dir.parent / p


def node_params(path: Path, node: str) -> dict[str, Any]:
    """The ros__parameters of `node` in a ROS params file (keys `/**`, `/**/node`, `node`, `/ns/node`)."""
    if not path.is_file():
        return {}
    doc = yaml.safe_load(path.read_text()) or {}
    out: dict[str, Any] = {}
    for key, sec in doc.items():
        if not isinstance(sec, dict) or "ros__parameters" not in sec:
            continue
        if key == "/**" or key.rstrip("/").split("/")[-1] == node:
            out.update(sec["ros__parameters"] or {})
    return out


def load_settings(config_dir: Path, hardware_dir: Path) -> Settings:
    """Each driver's parameters: config/<driver>.yaml, then config/hardware/<driver>.yaml over it."""
    params = {d: {**node_params(config_dir / f"{d}.yaml", d), **node_params(hardware_dir / f"{d}.yaml", d)}
              for d in DRIVERS}
    return Settings(config_dir=config_dir, hardware_dir=hardware_dir, params=params)


def zones_checks(s: Settings) -> list[Check]:
    """The zones artifact exists, was built from this cell.yaml and by this build code."""
    from aliquot_planner.config import load_cell_config
    from aliquot_planner.zones import artifact

    out = []
    pairs: dict[tuple[Path, Path], list[str]] = {}
    for d in DRIVERS:
        p = s.params.get(d, {})
        key = (s.resolve(p.get("cell_config") or "config/cell.yaml"), s.resolve(p.get("zones_dir") or "build/zones"))
        pairs.setdefault(key, []).append(d)
    for (cell_path, zdir), users in pairs.items():
        cell = load_cell_config(cell_path)
        name = f"zones artifact ({', '.join(users)})"
        try:
            meta = artifact.read_meta(zdir)
        except artifact.ZoneArtifactError as exc:
            out.append(Check(name, FAIL, f"{zdir}: {exc}", "build it: `aliquot zones build --config "
                                                         "config/cell.yaml --out build/zones`"))
            continue
        if meta.get("config_sha256") != cell.sha256:
            out.append(Check(name, FAIL, f"{zdir} was built from another cell.yaml (config "
                                         f"{str(meta.get('config_sha256'))[:12]}…, this one {cell.sha256[:12]}…)",
                             "rebuild: `aliquot zones build --config config/cell.yaml --out build/zones`"))
        elif not artifact.is_current(zdir, cell.sha256):
            out.append(Check(name, FAIL, f"{zdir} was built by other zone-building code",
                             "rebuild: `aliquot zones build --config config/cell.yaml --out build/zones`"))
        else:
            out.append(Check(name, OK, f"{zdir} matches {cell.path or 'cell.yaml'} (config {cell.sha256[:12]}…)"))
    return out


def layout_checks(s: Settings) -> list[Check]:
    """Every site of cell.yaml's layout within reach: the delta's tip sites by its closed-form IK within the
    joint limits, the AUBO's tube sites (flange above the mouth) by its IK from the placement in the artifact."""
    from aliquot_planner.config import load_cell_config
    from aliquot_planner.kinematics import aubo_ik
    from aliquot_planner.kinematics import delta as dk
    from aliquot_planner.zones import artifact

    p = s.params.get("aubo_driver", {})
    cell = load_cell_config(s.resolve(p.get("cell_config") or "config/cell.yaml"))
    lay = cell.section("layout")
    out = []
    for key in ("new_tips_m", "used_tips_m", "small_tubes_m", "photo_point_m"):
        if key not in lay:
            out.append(Check(f"layout {key} (delta)", FAIL, "missing from cell.yaml layout"))
            continue
        tip = np.asarray(lay[key], dtype=float)
        platform = tip + np.array([0.0, 0.0, cell.delta.tool_length])
        theta, ok = dk.ik(platform, cell.delta)
        ok = bool(np.all(ok)) and bool(np.all(dk.within_limits(theta, cell.delta)))
        out.append(Check(f"layout {key} (delta)", OK if ok else FAIL,
                         f"tip at {np.round(tip, 3).tolist()} m " + ("within reach and joint limits" if ok else
                                                                     "out of the delta's reach or joint limits"),
                         "" if ok else "correct the site in cell.yaml layout, then rebuild the zones"))
    try:
        base = np.asarray(artifact.read_meta(s.resolve(p.get("zones_dir") or "build/zones"))["placement_O_m"],
                          dtype=float)
    except (artifact.ZoneArtifactError, KeyError) as exc:
        return out + [Check("layout (AUBO)", FAIL, f"no AUBO placement to check against: {exc}",
                            "build the zones artifact first")]
    g = cell.aubo
    for key in ("new_rack_m", "spent_rack_m", "photo_point_m"):
        if key not in lay:
            out.append(Check(f"layout {key} (AUBO)", FAIL, "missing from cell.yaml layout"))
            continue
        mouth = np.asarray(lay[key], dtype=float)
        r = aubo_ik.solve(mouth, g, base=base, tol_m=1e-3)
        # Position only: the flange's orientation at each site is the offline plan check's (cell/plancheck.py).
        out.append(Check(f"layout {key} (AUBO)", OK if r.ok else FAIL,
                         f"tube mouth at {np.round(mouth, 3).tolist()} m from the base at "
                         f"{np.round(base, 3).tolist()} m: flange " + ("within reach" if r.ok else
                                                                       f"out of reach by {r.position_error_m:.3f} m"),
                         "" if r.ok else "correct the site in cell.yaml layout"))
    return out


def driver_checks(s: Settings) -> list[Check]:
    """The checks each installed driver registers under the entry-point group aliquot.preflight."""
    out = []
    found = {ep.name: ep for ep in entry_points(group=GROUP)}
    for d in DRIVERS:
        ep = found.get(d)
        if ep is None:
            out.append(Check(d, FAIL, f"no preflight checks registered for {d} (is aliquot_{d} installed?)"))
            continue
        try:
            out += list(ep.load()(s))
        except Exception as exc:  # noqa: BLE001 - a broken check is itself a finding
            out.append(Check(d, FAIL, f"its preflight checks failed to run: {exc!r}"))
    return out


def run(config_dir: Path, hardware_dir: Path) -> list[Check]:
    """Every check, in the order a person fixes them: zones, layout, then each driver."""
    s = load_settings(config_dir, hardware_dir)
    return zones_checks(s) + layout_checks(s) + driver_checks(s)


def report(checks: list[Check]) -> dict[str, Any]:
    """JSON form: every check and the verdict (ready when nothing FAILs)."""
    return {"ready": not any(c.level == FAIL for c in checks), "checks": [asdict(c) for c in checks]}
