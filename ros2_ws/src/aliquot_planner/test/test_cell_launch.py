"""launch/cell.launch.py cannot run here (no ros2 launch on PyPI): it must compile, describe the same graph as
the demo, and name only executables that the packages' setup.py declare."""
import ast
import re
from pathlib import Path

import yaml

PKG = Path(__file__).resolve().parents[1]
SRC = PKG.parent


def _console_scripts() -> dict[str, set[str]]:
    out = {}
    for setup in SRC.glob("*/setup.py"):
        text = setup.read_text()
        out[setup.parent.name] = set(re.findall(r"'([a-z_]+) = [a-z_.]+:main'", text))
    return out


def test_launch_file_compiles_and_names_real_executables():
    path = PKG / "launch" / "cell.launch.py"
    tree = ast.parse(path.read_text(), filename=str(path))
    compile(tree, str(path), "exec")
    scripts = _console_scripts()
    nodes = []
    for call in ast.walk(tree):
        if isinstance(call, ast.Call) and getattr(call.func, "id", "") == "Node":
            kw = {k.arg: k.value.value for k in call.keywords if isinstance(k.value, ast.Constant)}
            nodes.append((kw["package"], kw["executable"]))
    # the demo's graph, and the operator panel a lab runs beside it
    assert {e for _, e in nodes} == {"delta_driver", "aubo_driver", "coordinator", "sequencer", "sim_vision",
                                     "recorder", "contact_monitor", "robot_markers", "zones_publisher",
                                     "operator_panel"}
    for pkg, exe in nodes:
        assert exe in scripts[pkg], f"{pkg} declares no console script {exe}"
    cmds = [ast.literal_eval(e.elts[0]) for e in ast.walk(tree)
            if isinstance(e, ast.List) and e.elts and isinstance(e.elts[0], ast.Constant)
            and e.elts[0].value in ("delta_emulator", "aubo_emulator")]
    assert sorted(cmds) == ["aubo_emulator", "delta_emulator"]
    assert "aubo_emulator" in scripts["aliquot_aubo_driver"] and "delta_emulator" in scripts["aliquot_delta_driver"]
    assert "launch/*.py" in (PKG / "setup.py").read_text()


def test_real_cell_launch_uses_the_hardware_overlay_and_no_emulator():
    path = PKG / "launch" / "real_cell.launch.py"
    text = path.read_text()
    tree = ast.parse(text, filename=str(path))
    compile(tree, str(path), "exec")
    scripts = _console_scripts()
    nodes = []
    for call in ast.walk(tree):
        if isinstance(call, ast.Call) and getattr(call.func, "id", "") == "Node":
            kw = {k.arg: k.value for k in call.keywords}
            nodes.append((kw["package"].value, kw["executable"].value, ast.unparse(kw["parameters"])))
    assert {e for _, e, _ in nodes} == {"delta_driver", "aubo_driver", "coordinator", "sequencer", "recorder",
                                        "contact_monitor", "zones_publisher"}
    for pkg, exe, params in nodes:
        assert exe in scripts[pkg], f"{pkg} declares no console script {exe}"
        if exe.endswith("_driver"):
            # The overlay comes last, so it wins; the real drivers never autostart and never run sim.
            assert params.endswith(f"_hw('{exe}.yaml')]"), params
    assert "emulator" not in "".join(e for _, e, _ in nodes) and "sim_vision" not in text.split('"""', 2)[2]
    hw = PKG / "config" / "hardware"
    for drv in ("delta_driver", "aubo_driver"):
        sec = next(iter(yaml.safe_load((hw / f"{drv}.yaml").read_text()).values()))["ros__parameters"]
        assert sec["backend"] in ("modbus", "arcs") and sec["autostart"] is False
    assert "config/hardware/*.yaml" in (PKG / "setup.py").read_text()
