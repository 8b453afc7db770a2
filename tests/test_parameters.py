"""Parameter schemas: every YAML key in config/ is a declared parameter of its node, every declared one is
documented (docs/parameters.md is what the schemas generate), and a running node serves full descriptors,
refuses values out of range and changes of read-only parameters, with the reason."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
import rclpy
import yaml
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import DescribeParameters, SetParameters
from rclpy.exceptions import InvalidParameterValueException
from rclpy.parameter import Parameter

from aliquot_planner import paramschema
from aliquot_planner.cell.params import CycleParams

ROOT = Path(__file__).resolve().parents[1]


def declared(node: str) -> set[str]:
    """The parameters a node declares: its schema; a driver's, the framework's common ones with its own
    (guarded.node: the shell declares {**COMMON_PARAMS, **PARAMS})."""
    registered = paramschema.schemas()
    if node in registered:
        return set(registered[node].names())
    from aliquot_planner.guarded.node import COMMON_PARAMS
    if node == "delta_driver":
        from aliquot_delta_driver import node as dn
        return set(COMMON_PARAMS) | set(dn.PARAMS)
    if node == "aubo_driver":
        from aliquot_aubo_driver import node as an
        return set(COMMON_PARAMS) | set(an.AuboDriverNode.PARAMS)
    raise KeyError(node)


#: Keys of config/sequencer.yaml that are the cycle model's (read from params_file), not ROS parameters.
CYCLE_KEYS = {f.name for f in dataclasses.fields(CycleParams)}


def yaml_sections():
    """(file, node, keys) for every ros__parameters section in config/ and config/hardware/, and demo.yaml's
    per-node overrides (passed to the nodes as -p)."""
    for f in sorted([*(ROOT / "config").glob("*.yaml"), *(ROOT / "config" / "hardware").glob("*.yaml")]):
        doc = yaml.safe_load(f.read_text()) or {}
        for key, sec in doc.items():
            if isinstance(sec, dict) and "ros__parameters" in sec:
                node = f.stem if key == "/**" else key.rstrip("/").split("/")[-1]
                yield f.relative_to(ROOT), node, set(sec["ros__parameters"] or {})
    demo = yaml.safe_load((ROOT / "config" / "demo.yaml").read_text())
    for node in ("sequencer", "delta_driver", "aubo_driver"):
        if isinstance(demo.get(node), dict):
            yield Path("config/demo.yaml"), node, set(demo[node])


def test_every_yaml_key_is_a_declared_parameter():
    seen = set()
    for f, node, keys in yaml_sections():
        seen.add(node)
        allowed = declared(node) | (CYCLE_KEYS if node == "sequencer" else set())
        unknown = sorted(keys - allowed)
        assert not unknown, f"{f} sets {unknown} for {node}, which does not declare them (a typo is ignored by ROS)"
    assert set(paramschema.NODES) <= seen, f"no config for {sorted(set(paramschema.NODES) - seen)}"


def test_the_sequencer_params_file_only_adds_cycle_keys():
    overlap = sorted(CYCLE_KEYS & declared("sequencer"))
    assert not overlap, f"{overlap} are both node parameters and cycle-model keys: one value in one place"


def test_every_declared_parameter_is_documented():
    text = (ROOT / "docs" / "parameters.md").read_text()
    assert text == paramschema.document(), "docs/parameters.md is stale: run `python -m aliquot_planner.paramschema`"
    for rel in paramschema.README_TABLES:
        readme = (ROOT / rel).read_text()
        assert readme == paramschema.fill_tables(readme), f"{rel}: parameter tables are stale: run " \
                                                          "`python -m aliquot_planner.paramschema`"
    for node, s in paramschema.schemas().items():
        section = text.split(f"## `/aliquot/{node}`", 1)[1].split("\n## ", 1)[0]
        for p in s.params:
            assert f"| `{p.name}` |" in section and p.description, (node, p.name)


def test_yaml_values_are_in_range():
    for f, node, _keys in yaml_sections():
        if node not in paramschema.schemas() or f.name == "demo.yaml":
            continue
        doc = yaml.safe_load((ROOT / f).read_text())
        values = next(sec["ros__parameters"] for sec in doc.values() if isinstance(sec, dict))
        s = paramschema.schemas()[node]
        for k, v in values.items():
            if k in s.by_name:
                assert not s.by_name[k].problem(v), f"{f} {k}: {s.by_name[k].problem(v)}"


def test_param_rules():
    P = paramschema.Param
    with pytest.raises(ValueError, match="outside"):
        P("x_s", 5.0, "a", "s", 0.0, 1.0)
    with pytest.raises(ValueError, match="description"):
        P("x", 1, "")
    p = P("v", [0.0], "a", "m", -1.0, 1.0, length=(1, 3))
    assert p.kind == "double_array" and p.problem([0.0, 2.0, 0.0]) and p.problem([0.0, 0.0]) and not p.problem([1.0])
    assert P("m", "a", "x", choices=("a", "b")).problem("c")
    assert P("n", 1.0, "x", "", 0.0, 2.0).problem(float("nan"))


@pytest.fixture
def ctx():
    c = rclpy.Context()
    rclpy.init(context=c)
    yield c
    rclpy.shutdown(context=c)


def _call(node, probe, ex, srv_type, name, req):
    cli = probe.create_client(srv_type, name)
    assert cli.wait_for_service(timeout_sec=10.0)
    fut = cli.call_async(req)
    ex.spin_until_future_complete(fut, timeout_sec=10.0)
    return fut.result()


@pytest.mark.ros
def test_running_nodes_serve_descriptors_and_refuse_bad_values(ctx, zones_dir):
    from rclpy.executors import SingleThreadedExecutor

    from aliquot_planner.nodes.coordinator import Coordinator
    from aliquot_planner.nodes.sequencer import Sequencer

    with pytest.raises(InvalidParameterValueException):
        Coordinator(context=ctx, parameter_overrides=[Parameter("delay_tolerance_s", value=-1.0)]).destroy_node()
    with pytest.raises(ValueError, match="not one of"):
        Coordinator(context=ctx, parameter_overrides=[Parameter("mode", value="fly")]).destroy_node()
    coord = Coordinator(context=ctx, namespace="/aliquot")
    seq = Sequencer(context=ctx, parameter_overrides=[Parameter("zones_dir", value=str(zones_dir))])
    probe = rclpy.create_node("probe", namespace="/aliquot", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    for n in (coord, seq, probe):
        ex.add_node(n)
    try:
        r = _call(coord, probe, ex, DescribeParameters, "/aliquot/coordinator/describe_parameters",
                  DescribeParameters.Request(names=["delay_tolerance_s", "mode", "max_tubes"]))
        d = {x.name: x for x in r.descriptors}
        assert d["delay_tolerance_s"].description.endswith("[s]") and d["delay_tolerance_s"].read_only
        fr = d["delay_tolerance_s"].floating_point_range[0]
        assert (fr.from_value, fr.to_value) == (0.0, 1e6)
        assert d["max_tubes"].integer_range[0].to_value == 10000 and "stop, motion" in d["mode"].additional_constraints

        def set_(node_name, name, ptype, **val):
            req = SetParameters.Request(parameters=[ParameterMsg(name=name, value=ParameterValue(type=ptype, **val))])
            return _call(None, probe, ex, SetParameters, f"/aliquot/{node_name}/set_parameters", req).results[0]

        res = set_("coordinator", "delay_tolerance_s", ParameterType.PARAMETER_DOUBLE, double_value=0.3)
        assert not res.successful and "read-only" in res.reason
        res = set_("sequencer", "delay_s", ParameterType.PARAMETER_DOUBLE, double_value=4.0)
        assert res.successful and seq.get_parameter("delay_s").value == 4.0
        res = set_("sequencer", "delay_s", ParameterType.PARAMETER_DOUBLE, double_value=-2.0)
        assert not res.successful and seq.get_parameter("delay_s").value == 4.0
        res = set_("sequencer", "strategy", ParameterType.PARAMETER_STRING, string_value="teleport")
        assert not res.successful and "not one of" in res.reason and seq.get_parameter("strategy").value == "photo"
        res = set_("sequencer", "strategy", ParameterType.PARAMETER_STRING, string_value="motion")
        assert res.successful
    finally:
        ex.shutdown()
        for n in (coord, seq, probe):
            n.destroy_node()


def test_the_demos_coordinator_overrides_are_in_range(tmp_path):
    """The demo passes -p overrides per strategy (a 1e6 s tolerance = never relocate): each one is declared
    and in range, or the coordinator would refuse to start in the middle of `make demo`."""
    from aliquot_planner.cell.cycle import STRATEGIES
    from aliquot_planner.demo import coordinator_overrides

    s = paramschema.schemas()["coordinator"]
    for strategy in STRATEGIES:
        for delay in (0.0, 2.0, 9.0):
            for o in coordinator_overrides(strategy, delay, 2.0, tmp_path / "cell.yaml"):
                k, v = o.split(":=", 1)
                assert k in s.by_name, o
                val = yaml.safe_load(v) if k != "cell_config" else v
                assert not s.by_name[k].problem(val), f"{strategy}: {o}: {s.by_name[k].problem(val)}"
