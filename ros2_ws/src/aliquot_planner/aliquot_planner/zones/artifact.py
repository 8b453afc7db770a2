"""The zones artifact on disk: DIR/zones.npz (grid and zones as dense boolean grids) and DIR/zones.json.

zones.npz: grid_lo (3,) int, grid_shape (3,) int, delta_m, and one array per zone over that grid (bool, or
uint16 bit grids aubo_W_bits / aubo_B_bits with bit mode·n_ctx + ctx). zones.json: placement, home,
volumes, reductions, config_sha256 and the inputs it hashes (config_inputs), arrays_sha256 (the hash of every
array of zones.npz, checked at load), delta_m, timings and the paper's figures.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from aliquot_planner.zones.grid import Grid

NPZ, JSON = "zones.npz", "zones.json"


class ZoneArtifactError(RuntimeError):
    """The zones artifact is missing, unreadable, or was built from another cell configuration."""


@dataclass
class Artifact:
    """A loaded artifact: the grid, the zone arrays and the json metadata."""

    grid: Grid
    arrays: dict[str, np.ndarray]
    meta: dict[str, Any]


#: Keys every zones.json must hold for the guard and the sequencer.
REQUIRED_META = ("config_sha256", "arrays_sha256", "placement_O_m", "home_m", "delta_m")


def arrays_sha256(arrays: dict[str, np.ndarray]) -> str:
    """sha256 over every array of zones.npz (name, dtype, shape and bytes, in name order)."""
    import hashlib

    h = hashlib.sha256()
    for k in sorted(arrays):
        a = np.ascontiguousarray(arrays[k])
        h.update(f"{k}\0{a.dtype.str}\0{a.shape}\0".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _npz_arrays(grid: Grid, arrays: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    return {"grid_lo": np.asarray(grid.lo, np.int64), "grid_shape": np.asarray(grid.shape, np.int64),
            "delta_m": np.float64(grid.delta), **arrays}


def save(out_dir: str | Path, grid: Grid, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
    """Write zones.npz then zones.json (the json last, so a present json means a complete artifact); the
    json holds the arrays' hash, so a changed or partial npz is refused at load."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    full = _npz_arrays(grid, arrays)
    meta["arrays_sha256"] = arrays_sha256(full)   # in the caller's mapping too (the CLI rewrites the json)
    tmp = out / (NPZ + ".tmp.npz")
    np.savez_compressed(tmp, **full)
    tmp.replace(out / NPZ)
    tmpj = out / (JSON + ".tmp")
    tmpj.write_text(json.dumps(meta, indent=2, sort_keys=False) + "\n")
    tmpj.replace(out / JSON)


def read_meta(art_dir: str | Path) -> dict[str, Any]:
    """zones.json of an artifact (ZoneArtifactError when missing or malformed)."""
    p = Path(art_dir) / JSON
    try:
        return json.loads(p.read_text())
    except FileNotFoundError as exc:
        raise ZoneArtifactError(f"no zones artifact at {art_dir} ({JSON} missing); run "
                                f"`aliquot zones build --out {art_dir}`") from exc
    except (OSError, ValueError) as exc:
        raise ZoneArtifactError(f"unreadable {p}: {exc}") from exc


def _differences(a: Any, b: Any, path: str = "") -> list[str]:
    """Dotted keys where two config mappings differ, with both values."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for k in sorted(set(a) | set(b), key=str):
            out += _differences(a.get(k), b.get(k), f"{path}.{k}" if path else str(k))
        return out
    return [] if a == b else [f"{path}: artifact {a!r}, config {b!r}"]


def load(art_dir: str | Path, expect_sha256: str | None = None,
         expect_inputs: dict[str, Any] | None = None) -> Artifact:
    """Load an artifact, checked whole: zones.json complete, zones.npz readable with every array of the grid's
    shape and the hash zones.json gives; with expect_sha256, refuse one built from another configuration
    (naming the keys that differ when expect_inputs, the config's zone inputs, is given)."""
    meta = read_meta(art_dir)
    if not isinstance(meta, dict):
        raise ZoneArtifactError(f"{Path(art_dir) / JSON}: not a JSON object")
    missing = [k for k in REQUIRED_META if k not in meta]
    if missing:
        raise ZoneArtifactError(f"{Path(art_dir) / JSON} lacks {', '.join(missing)} (partial or old artifact); "
                                f"rebuild it with `aliquot zones build --out {art_dir}`")
    if expect_sha256 is not None and meta.get("config_sha256") != expect_sha256:
        diff = _differences(meta.get("config_inputs"), expect_inputs) if expect_inputs is not None else []
        what = ("; it differs in " + "; ".join(diff[:6])) if diff else ""
        raise ZoneArtifactError(
            f"zones artifact {art_dir} was built from config {str(meta.get('config_sha256'))[:12]}…, but this "
            f"cell config hashes to {expect_sha256[:12]}…{what}; rebuild it with `aliquot zones build`")
    try:
        with np.load(Path(art_dir) / NPZ) as z:
            arrays = {k: z[k] for k in z.files}
    except FileNotFoundError as exc:
        raise ZoneArtifactError(f"{Path(art_dir) / NPZ} missing (partial artifact); rebuild it") from exc
    except Exception as exc:  # zipfile.BadZipFile, EOFError, ValueError, OSError: a truncated or foreign file
        raise ZoneArtifactError(f"unreadable {Path(art_dir) / NPZ}: {type(exc).__name__}: {exc}") from exc
    got = arrays_sha256(arrays)
    if got != meta["arrays_sha256"]:
        raise ZoneArtifactError(f"{Path(art_dir) / NPZ} does not match {JSON} (arrays hash {got[:12]}…, expected "
                                f"{str(meta['arrays_sha256'])[:12]}…): changed or partly written; rebuild it")
    for k in ("grid_lo", "grid_shape", "delta_m"):
        if k not in arrays:
            raise ZoneArtifactError(f"{Path(art_dir) / NPZ} lacks {k}")
    grid = Grid(tuple(int(v) for v in arrays.pop("grid_lo")), tuple(int(v) for v in arrays.pop("grid_shape")),
                float(arrays.pop("delta_m")))
    for k, v in arrays.items():
        if v.shape != grid.shape:
            raise ZoneArtifactError(f"zone {k} has shape {v.shape}, grid is {grid.shape}")
    return Artifact(grid, arrays, meta)


def build_code_sha256() -> str:
    """Hash of the source that computes the zones (zones/, kinematics/, config.py): `--if-stale` rebuilds an
    artifact that an older build code wrote. The drivers check only the config hash (ZoneGuard.load)."""
    import hashlib

    pkg = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for p in sorted([*(pkg / "zones").glob("*.py"), *(pkg / "kinematics").glob("*.py"), pkg / "config.py"]):
        h.update(p.name.encode() + b"\0" + p.read_bytes())
    return h.hexdigest()


def is_current(art_dir: str | Path, sha256: str, delta_m: float | None = None) -> bool:
    """True when DIR holds a complete artifact of this config hash, written by this build code (and δ)."""
    try:
        meta = read_meta(art_dir)
    except ZoneArtifactError:
        return False
    if meta.get("config_sha256") != sha256 or not (Path(art_dir) / NPZ).is_file():
        return False
    if meta.get("code_sha256") != build_code_sha256():
        return False
    return delta_m is None or abs(float(meta.get("delta_m", -1)) - delta_m) < 1e-12
