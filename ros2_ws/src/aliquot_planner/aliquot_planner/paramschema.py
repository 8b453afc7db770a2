"""One parameter schema per node: name, type, default, unit, range, choices, description, read-only or live.

A Schema declares a node's ROS parameters with full descriptors (description, read_only, integer or
floating-point range, the choices as additional_constraints), refuses a value outside its range or choices
with the reason (at start-up and on a live change), and renders the node's table for docs/parameters.md.
Read-only parameters are read once at start (change them in config/<node>.yaml and restart); live ones are
read where they are used and may be set on the running node (`ros2 param set`, or any SetParameters client).

`python -m aliquot_planner.paramschema` rewrites docs/parameters.md from every registered schema and the tables
in the package README (README_TABLES).
"""
from __future__ import annotations

import argparse
import importlib
import math
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

#: Node name -> the module holding its SCHEMA. Drivers hook in by exposing SCHEMA the same way.
NODES = {
    "coordinator": "aliquot_planner.nodes.coordinator",
    "sequencer": "aliquot_planner.nodes.sequencer",
    "sim_vision": "aliquot_planner.nodes.sim_vision",
    "recorder": "aliquot_planner.nodes.recorder",
    "contact_monitor": "aliquot_planner.nodes.contact_monitor",
    "zones_publisher": "aliquot_planner.nodes.zones_publisher",
    "operator_panel": "aliquot_planner.nodes.operator_panel",
    "robot_markers": "aliquot_planner.nodes.robot_markers",
}


@dataclass(frozen=True)
class Param:
    """One parameter. lo/hi bound a number or every element of a number array (inclusive); choices list the
    allowed strings; live: may change while the node runs (else read-only: read once at start)."""

    name: str
    default: Any
    description: str
    unit: str = ""
    lo: float | None = None
    hi: float | None = None
    choices: tuple[str, ...] = ()
    live: bool = False
    length: tuple[int, ...] = ()   # allowed array lengths (empty: any)

    def __post_init__(self) -> None:
        if not self.description:
            raise ValueError(f"{self.name}: a parameter needs a description")
        if (self.lo is None) != (self.hi is None):
            raise ValueError(f"{self.name}: give both lo and hi, or neither")
        err = self.problem(self.default)
        if err:
            raise ValueError(f"{self.name}: default {self.default!r}: {err}")

    @property
    def kind(self) -> str:
        """bool | integer | double | string | double_array | integer_array | string_array."""
        d = self.default
        if isinstance(d, bool):
            return "bool"
        if isinstance(d, int):
            return "integer"
        if isinstance(d, float):
            return "double"
        if isinstance(d, str):
            return "string"
        if isinstance(d, (list, tuple)) and d:
            inner = {type(x) for x in d}
            if inner <= {float, int} and float in inner:
                return "double_array"
            if inner == {int}:
                return "integer_array"
            if inner == {str}:
                return "string_array"
        raise ValueError(f"{self.name}: cannot type the default {d!r} (arrays must be non-empty and uniform)")

    def problem(self, value: Any) -> str:
        """Why value is refused ('' when it is fine): out of range, not finite, not a choice, wrong length."""
        k = self.kind
        items = list(value) if k.endswith("_array") else [value]
        if k.endswith("_array") and self.length and len(items) not in self.length:
            return f"expected {' or '.join(map(str, self.length))} values, got {len(items)}"
        for x in items:
            if k.startswith(("double", "integer")):
                if isinstance(x, bool) or not isinstance(x, (int, float)):
                    return f"expected a number, got {x!r}"
                if not math.isfinite(float(x)):
                    return f"{x} is not finite"
                if self.lo is not None and not (self.lo <= float(x) <= self.hi):
                    return f"{x} is outside [{self.lo:g}, {self.hi:g}]" + (f" {self.unit}" if self.unit else "")
            if self.choices and x not in self.choices:
                return f"{x!r} is not one of {list(self.choices)}"
        return ""

    def range_text(self) -> str:
        if self.choices:
            return " \\| ".join(self.choices)
        if self.lo is not None:
            return f"[{self.lo:g}, {self.hi:g}]"
        return ""

    def descriptor(self):
        """rcl_interfaces/ParameterDescriptor with type, description, read_only, range and constraints."""
        from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType

        types = {"bool": ParameterType.PARAMETER_BOOL, "integer": ParameterType.PARAMETER_INTEGER,
                 "double": ParameterType.PARAMETER_DOUBLE, "string": ParameterType.PARAMETER_STRING,
                 "double_array": ParameterType.PARAMETER_DOUBLE_ARRAY,
                 "integer_array": ParameterType.PARAMETER_INTEGER_ARRAY,
                 "string_array": ParameterType.PARAMETER_STRING_ARRAY}
        desc = self.description + (f" [{self.unit}]" if self.unit else "")
        extra = []
        if self.choices:
            extra.append(f"one of: {', '.join(self.choices)}")
        if self.length:
            extra.append(f"{' or '.join(map(str, self.length))} values")
        if self.lo is not None and self.kind.endswith("_array"):
            extra.append(f"each value in [{self.lo:g}, {self.hi:g}]")
        d = ParameterDescriptor(name=self.name, type=types[self.kind], description=desc, read_only=not self.live,
                                additional_constraints="; ".join(extra))
        if self.lo is not None and self.kind == "double":
            d.floating_point_range = [FloatingPointRange(from_value=float(self.lo), to_value=float(self.hi), step=0.0)]
        elif self.lo is not None and self.kind == "integer":
            d.integer_range = [IntegerRange(from_value=int(self.lo), to_value=int(self.hi), step=1)]
        return d


@dataclass(frozen=True)
class Schema:
    """A node's parameters, in the order they are documented."""

    node: str
    params: tuple[Param, ...]
    summary: str = ""
    by_name: dict[str, Param] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        names = [p.name for p in self.params]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"{self.node}: parameters declared twice: {dup}")
        object.__setattr__(self, "by_name", {p.name: p for p in self.params})

    def names(self) -> list[str]:
        return [p.name for p in self.params]

    def declare(self, node) -> None:
        """Declare every parameter on an rclpy node; raise ValueError naming the first value refused."""
        from rclpy.parameter import Parameter

        for p in self.params:
            value = node.declare_parameter(p.name, p.default, p.descriptor()).value
            if isinstance(value, Parameter.Type):  # pragma: no cover - only with a NOT_SET default
                continue
            err = p.problem(value)
            if err:
                raise ValueError(f"parameter {p.name} of {node.get_fully_qualified_name()}: {err}")
        node.add_on_set_parameters_callback(self._on_set)

    def _on_set(self, params):
        from rcl_interfaces.msg import SetParametersResult

        for prm in params:
            spec = self.by_name.get(prm.name)
            if spec is None:
                continue
            err = spec.problem(prm.value)
            if err:
                return SetParametersResult(successful=False, reason=f"{prm.name}: {err}")
        return SetParametersResult(successful=True)

    def markdown(self) -> str:
        """The node's table: name, type, default, unit, range or choices, live, description."""
        rows = ["| name | type | default | unit | range | live | description |", "|---|---|---|---|---|---|---|"]
        for p in self.params:
            default = f"`{p.default!r}`" if not isinstance(p.default, str) else (f"`\"{p.default}\"`")
            default = default.replace("True", "true").replace("False", "false").replace("|", "\\|")
            rows.append(f"| `{p.name}` | {p.kind} | {default} | {p.unit} | {p.range_text()} | "
                        f"{'live' if p.live else 'read-only'} | {p.description.replace('|', chr(92) + '|')} |")
        return "\n".join(rows)


#: Entry-point group through which other packages register their nodes' schemas (name = node, value =
#: "module:SCHEMA"), e.g. in a driver's setup.py:
#: entry_points={'aliquot.parameters': ['delta_driver = aliquot_delta_driver.params:SCHEMA']}.
GROUP = "aliquot.parameters"


def schemas() -> dict[str, Schema]:
    """Every node's schema: the planner's (NODES), then those other packages register under GROUP."""
    from importlib.metadata import entry_points

    out = {n: importlib.import_module(m).SCHEMA for n, m in NODES.items()}
    for ep in sorted(entry_points(group=GROUP), key=lambda e: e.name):
        if ep.name not in out:
            out[ep.name] = ep.load()
    return out


HEADER = """# Parameters of every node

Generated from each node's parameter schema by `python -m aliquot_planner.paramschema` (do not edit by hand;
`tests/test_parameters.py` fails when this file and the code differ). Values come from `config/<node>.yaml`
(`--params-file`) or `-p name:=value`; a value outside its range or choices is refused with the reason, and the
node does not start. **read-only**: read once at start (edit the YAML and restart the node). **live**: may be
set on the running node (`ros2 param set /aliquot/<node> <name> <value>`, or a SetParameters call); the
sequencer's live parameters take effect at the next start of a cycle. `ros2 param describe` shows the same
descriptions and ranges. Units are SI; paths that are relative resolve from the checkout root (ALIQUOT_ROOT).
"""

DRIVERS_NOTE = """## Drivers

Both drivers (`/aliquot/delta_driver`, `/aliquot/aubo_driver`) are the guarded-driver framework
(`aliquot_planner/guarded/README.md`) with their own link parameters. The framework's parameters, the same
name and meaning on both (each driver's own default in `config/<robot>_driver.yaml`):

{table}

**safety**: a safety limit, read-only once configured (`set_parameters` answers how to change it: deactivate,
cleanup, set, configure); never negative or NaN. **live**: applied at once. **at start**: read when the node
starts (its timers). Every other parameter is read at configure and refused after it, so nothing is accepted
and ignored. The link, backend and device parameters of each driver are documented with units and meaning in
`config/delta_driver.yaml` and `config/aubo_driver.yaml` and in the packages' READMEs; the rules between the
robots (separation, scenario switch timeouts, meeting corridor) are the `safety:` section of `config/cell.yaml`.
The real cell's overrides are `config/hardware/*.yaml` ([bringup.md](bringup.md)).
"""


def drivers_note() -> str:
    """The Drivers section: the framework's common parameters (guarded.node.COMMON_PARAMS) as a table."""
    from aliquot_planner.guarded import node as gnode

    rows = ["| name | default | when | meaning |", "|---|---|---|---|"]
    for name, (default, meaning) in gnode.COMMON_PARAMS.items():
        when = ("safety" if name in gnode.SAFETY else "live" if name in gnode.LIVE else
                "at start" if name in gnode.AT_START else "configure")
        shown = "''" if default == "" else str(default).lower() if isinstance(default, bool) else default
        rows.append(f"| `{name}` | `{shown}` | {when} | {meaning.replace('|', '/')} |")
    return DRIVERS_NOTE.format(table="\n".join(rows))


def document() -> str:
    """docs/parameters.md."""
    parts = [HEADER]
    for name, s in schemas().items():
        parts.append(f"## `/aliquot/{name}`\n\n{s.summary}\n\n{s.markdown()}\n" if s.summary else
                     f"## `/aliquot/{name}`\n\n{s.markdown()}\n")
    if not {"delta_driver", "aubo_driver"} <= set(schemas()):
        parts.append(drivers_note())
    return "\n".join(parts)


#: Files whose `<!-- parameters: NODE -->` ... `<!-- /parameters -->` blocks get the node's table.
README_TABLES = ("ros2_ws/src/aliquot_planner/README.md",)
_BLOCK = re.compile(r"(<!-- parameters: (\w+) -->\n)(.*?)(<!-- /parameters -->)", re.S)


def fill_tables(text: str) -> str:
    """text with every parameters block replaced by its node's current table."""
    all_ = schemas()

    def repl(m):
        node = m.group(2)
        if node not in all_:
            raise KeyError(f"parameters block for unknown node {node!r}")
        return m.group(1) + all_[node].markdown() + "\n" + m.group(4)

    return _BLOCK.sub(repl, text)


def default_doc_path() -> Path:
    from aliquot_planner.config import repo_root

    return repo_root() / "docs" / "parameters.md"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m aliquot_planner.paramschema", description=__doc__.splitlines()[0])
    ap.add_argument("out", nargs="?", type=Path, default=None, help="default: docs/parameters.md of the checkout")
    a = ap.parse_args(argv)
    out = a.out or default_doc_path()
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(document(), encoding="utf-8")
    print(out)
    from aliquot_planner.config import repo_root

    for rel in README_TABLES:
        p = repo_root() / rel
        p.write_text(fill_tables(p.read_text(encoding="utf-8")), encoding="utf-8")
        print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main())
