"""Every package.xml lists what its package imports (as rosdep keys), and the packages depend one way only.

The imports are read from the source (ast, every `import` and `from ... import`, at any depth), so a lazy
import inside a function counts too. Standard-library modules are left out; every other top-level module
maps to one rosdep key (ROS packages under their own name). The package graph from the package.xml files
must be acyclic, and no package may import one that depends on it (the loop the AUBO IK and the pty relay
used to close between the planner and the drivers).
"""
from __future__ import annotations

import ast
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "ros2_ws" / "src"
PACKAGES = ("aliquot_msgs_py", "aliquot_planner", "aliquot_delta_driver", "aliquot_aubo_driver")

#: Python module -> rosdep key (rosdistro rosdep/python.yaml; `-pip` keys are PyPI-only there).
PY_KEYS = {
    "numpy": "python3-numpy",
    "scipy": "python3-scipy",
    "numba": "python3-numba",
    "yaml": "python3-yaml",
    "ruamel": "python3-ruamel.yaml",
    "matplotlib": "python3-matplotlib",
    "serial": "python3-serial",
    "pymodbus": "python3-pymodbus",
    "rosbags": "python3-rosbags-pip",
    "aiohttp": "python3-aiohttp",
    "selenium": "python3-selenium",
    "mcap": "mcap-ros2-support",        # the rosdep key of mcap-ros2-support, which brings mcap with it
    "mcap_ros2": "mcap-ros2-support",
    "pytest": "python3-pytest",
    "hypothesis": "python3-hypothesis",
    "jsonschema": "python3-jsonschema",
}
#: ROS packages imported under their own name.
ROS_KEYS = {
    "rclpy", "std_msgs", "sensor_msgs", "geometry_msgs", "trajectory_msgs", "diagnostic_msgs",
    "visualization_msgs", "std_srvs", "lifecycle_msgs", "builtin_interfaces", "rcl_interfaces", "launch",
    "launch_ros", "ament_index_python",
}
#: Imported but deliberately not a dependency, each with its reason.
NOT_DEPENDENCIES = {
    "pyaubo_sdk": "optional: AUBO's own SDK, used only by backend 'pyaubo' and its conformance test; no rosdep key",
    "conftest": "pytest's conftest of the checkout",
}
#: Listed without a Python import, each with its reason.
LISTED_WITHOUT_IMPORT = {
    "python3-pytest": "runs the package's tests",
}


def imported_modules(paths: list[Path]) -> set[str]:
    """Top-level names of every absolute import in the .py files under paths."""
    out: set[str] = set()
    for base in paths:
        files = [base] if base.is_file() else sorted(base.rglob("*.py"))
        for f in files:
            tree = ast.parse(f.read_text(encoding="utf-8"), filename=str(f))
            for node in ast.walk(tree):
                if isinstance(node, ast.Import):
                    out.update(a.name.split(".")[0] for a in node.names)
                elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                    out.add(node.module.split(".")[0])
    return out


def third_party(mods: set[str], own: str) -> set[str]:
    """mods without the standard library, the package itself and __future__."""
    return {m for m in mods if m not in sys.stdlib_module_names and m != own and m != "__future__"}


def key_of(mod: str) -> str | None:
    """The rosdep key of a module (None: not a dependency by design); KeyError when unknown."""
    if mod in NOT_DEPENDENCIES:
        return None
    if mod in PACKAGES or mod in ROS_KEYS:
        return mod
    return PY_KEYS[mod]


def manifest(pkg: str) -> dict[str, set[str]]:
    """The package.xml's dependencies by tag: run (depend, exec_depend), test (test_depend)."""
    root = ET.parse(SRC / pkg / "package.xml").getroot()
    tags = lambda *t: {e.text.strip() for n in t for e in root.findall(n)}  # noqa: E731
    return {"run": tags("depend", "exec_depend"), "test": tags("depend", "test_depend")}


def runtime_sources(pkg: str) -> list[Path]:
    paths = [SRC / pkg / pkg]
    if (SRC / pkg / "launch").is_dir():
        paths.append(SRC / pkg / "launch")
    return paths


@pytest.mark.parametrize("pkg", PACKAGES)
def test_every_runtime_import_is_an_exec_depend(pkg):
    mods = third_party(imported_modules(runtime_sources(pkg)), pkg)
    unknown = sorted(m for m in mods if m not in NOT_DEPENDENCIES and m not in PACKAGES and m not in ROS_KEYS
                     and m not in PY_KEYS)
    assert not unknown, f"{pkg} imports {unknown}: add their rosdep keys to PY_KEYS/ROS_KEYS and package.xml"
    need = {key_of(m) for m in mods} - {None}
    missing = sorted(need - manifest(pkg)["run"])
    assert not missing, f"{pkg}/package.xml lacks <exec_depend> for {missing}"


@pytest.mark.parametrize("pkg", PACKAGES)
def test_every_test_import_is_a_test_or_exec_depend(pkg):
    tdir = SRC / pkg / "test"
    if not tdir.is_dir():
        pytest.skip(f"{pkg} has no test directory")
    mods = third_party(imported_modules([tdir]), pkg)
    need = {key_of(m) for m in mods} - {None}
    m = manifest(pkg)
    missing = sorted(need - m["run"] - m["test"])
    assert not missing, f"{pkg}/package.xml lacks <test_depend> for {missing}"


@pytest.mark.parametrize("pkg", PACKAGES)
def test_nothing_is_listed_that_is_not_imported(pkg):
    used = {key_of(m) for m in third_party(imported_modules(runtime_sources(pkg)), pkg)} - {None}
    tdir = SRC / pkg / "test"
    used_t = ({key_of(m) for m in third_party(imported_modules([tdir]), pkg)} - {None}) if tdir.is_dir() else set()
    m = manifest(pkg)
    stale = sorted(m["run"] - used - set(LISTED_WITHOUT_IMPORT))
    assert not stale, f"{pkg}/package.xml lists {stale} as run dependencies but nothing imports them"
    stale_t = sorted(m["test"] - m["run"] - used_t - used - set(LISTED_WITHOUT_IMPORT))
    assert not stale_t, f"{pkg}/package.xml lists {stale_t} as test dependencies but no test imports them"


def test_package_graph_is_acyclic_and_imports_follow_it():
    deps = {p: (manifest(p)["run"] | manifest(p)["test"]) & set(PACKAGES) for p in PACKAGES}
    order: list[str] = []
    todo = dict(deps)
    while todo:
        ready = sorted(p for p, d in todo.items() if d <= set(order))
        assert ready, f"dependency cycle among {sorted(todo)}: {todo}"
        order += ready
        for p in ready:
            del todo[p]
    for p in PACKAGES:
        srcs = runtime_sources(p) + ([SRC / p / "test"] if (SRC / p / "test").is_dir() else [])
        ours = imported_modules(srcs) & set(PACKAGES) - {p}
        assert ours <= deps[p], f"{p} imports {sorted(ours - deps[p])} without depending on it"
        for q in ours:
            assert p not in deps[q], f"{p} imports {q}, which depends on {p}: a loop"


def test_the_scanner_sees_lazy_imports(tmp_path):
    f = tmp_path / "m.py"
    f.write_text("import os\n\ndef f():\n    from pymodbus.client import X\n    import numpy.linalg\n")
    assert third_party(imported_modules([f]), "x") == {"pymodbus", "numpy"}
