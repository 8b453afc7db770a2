"""JSON Schema (draft 2020-12) of every payload, generated from the payload classes' field specs.

One command writes them: `python -m aliquot_msgs_py.schemas [OUT_DIR]` (default: docs/schemas of the checkout),
one `<Name>.v<version>.schema.json` per payload and an `index.json`. The schemas say what the classes check
field by field (type, range, length, choices, null); the cross-field rules the classes also check (e.g. the
levels of TubePhotographed strictly decreasing) are in each schema's description, so a schema-valid payload
can still be refused, with the reason, by the node that reads it.
"""
from __future__ import annotations

import argparse
import dataclasses
import inspect
import json
import sys
from pathlib import Path
from typing import Any

from aliquot_msgs_py.payloads import PAYLOADS, Payload, Spec

DRAFT = "https://json-schema.org/draft/2020-12/schema"
ID_BASE = "https://aliquot-cell.example/schemas/"

#: Unit of a field by its name's suffix (SI at every interface).
UNITS = (("_m3", "m³"), ("_mps", "m/s"), ("_rad", "rad"), ("_s", "s"), ("_m", "m"))

#: Cross-field rules each class's _check enforces beyond its fields' specs, said in words.
RULES = {
    "TubePhotographed": ["levels_m strictly decreasing (the surface first, then each fraction boundary lower down)",
                         "aliquot_volume_m3 > 0 when aliquot_count > 0"],
    "RobotStatus": ["joint_positions_rad, when given, as long as joint_names",
                    "state FAULT needs a non-empty fault"],
}


def unit_of(name: str) -> str | None:
    """The SI unit a field name's suffix declares (None: dimensionless or text)."""
    for suffix, unit in UNITS:
        if name.endswith(suffix):
            return unit
    return None


def _bounds(s: Spec) -> dict[str, Any]:
    out: dict[str, Any] = {}
    if s.lo is not None:
        out["minimum"] = s.lo
    if s.hi is not None:
        out["maximum"] = s.hi
    return out


def field_schema(name: str, s: Spec) -> dict[str, Any]:
    """The schema of one field from its Spec."""
    k = s.kind
    if k == "str":
        d: dict[str, Any] = {"type": "string"}
        if s.min_len:
            d["minLength"] = s.min_len
        if s.max_len is not None:
            d["maxLength"] = s.max_len
    elif k == "enum":
        d = {"enum": [c for c in s.choices if c is not None]}
        if None in s.choices or s.nullable:
            d["enum"].append(None)
    elif k == "bool":
        d = {"type": "boolean"}
    elif k == "int":
        d = {"type": "integer", **_bounds(s)}
    elif k == "float":
        d = {"type": "number", **_bounds(s)}
    elif k in ("vec3", "floats"):
        d = {"type": "array", "items": {"type": "number", **_bounds(s)}}
        lo, hi = (3, 3) if k == "vec3" else (s.min_len, s.max_len)
        if lo:
            d["minItems"] = lo
        if hi is not None:
            d["maxItems"] = hi
    elif k == "strs":
        d = {"type": "array", "items": {"type": "string"}}
    elif k == "dict":
        d = {"type": "object"}
    else:
        raise ValueError(f"{name}: no JSON Schema for spec kind {k!r}")
    if s.nullable and "type" in d:
        d["type"] = [d["type"], "null"]
    unit = unit_of(name)
    if unit:
        d["description"] = f"[{unit}]" + (" in frame `cell`" if k == "vec3" else "")
    return d


def json_schema(cls: type[Payload]) -> dict[str, Any]:
    """The JSON Schema of one payload class."""
    props: dict[str, Any] = {"schema": {"const": cls.schema()}}
    required = ["schema"]
    for f in dataclasses.fields(cls):
        spec = cls.SPECS[f.name]
        props[f.name] = field_schema(f.name, spec)
        if f.default is not dataclasses.MISSING:
            props[f.name]["default"] = f.default
        elif f.default_factory is not dataclasses.MISSING:
            props[f.name]["default"] = f.default_factory()
        if spec.required:
            required.append(f.name)
    desc = inspect.cleandoc(cls.__doc__ or "")
    rules = RULES.get(cls.NAME, [])
    if rules:
        desc += "\n\nAlso checked: " + "; ".join(rules) + "."
    desc += "\n\nNumbers must be finite (NaN and Infinity are refused). Carried as JSON text in std_msgs/String."
    return {
        "$schema": DRAFT,
        "$id": f"{ID_BASE}{file_name(cls)}",
        "title": cls.schema(),
        "description": desc,
        "type": "object",
        "properties": props,
        "required": required,
        "additionalProperties": False,
    }


def file_name(cls: type[Payload]) -> str:
    return f"{cls.NAME}.v{cls.VERSION}.schema.json"


def render(doc: dict[str, Any]) -> str:
    """Stable text of a schema (sorted-free: field order as in the class; two-space indent; newline at end)."""
    return json.dumps(doc, indent=2, ensure_ascii=False, allow_nan=False) + "\n"


def documents() -> dict[str, str]:
    """Every file of docs/schemas: file name -> text."""
    out = {file_name(c): render(json_schema(c)) for c in PAYLOADS.values()}
    index = {"payloads": {s: file_name(c) for s, c in sorted(PAYLOADS.items())},
             "generated_by": "python -m aliquot_msgs_py.schemas"}
    out["index.json"] = render(index)
    return out


def default_out_dir() -> Path:
    """docs/schemas of the checkout this package is installed from (editable install or source tree)."""
    return Path(__file__).resolve().parents[4] / "docs" / "schemas"


def write(out_dir: Path) -> list[Path]:
    """Write every schema into out_dir (and delete stale *.schema.json there); the paths written."""
    out_dir.mkdir(parents=True, exist_ok=True)
    docs = documents()
    for old in out_dir.glob("*.schema.json"):
        if old.name not in docs:
            old.unlink()
    paths = []
    for name, text in docs.items():
        p = out_dir / name
        p.write_text(text, encoding="utf-8")
        paths.append(p)
    return paths


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m aliquot_msgs_py.schemas", description=__doc__.splitlines()[0])
    ap.add_argument("out_dir", nargs="?", type=Path, default=None, help="default: docs/schemas of the checkout")
    a = ap.parse_args(argv)
    for p in write(a.out_dir or default_out_dir()):
        print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main())
