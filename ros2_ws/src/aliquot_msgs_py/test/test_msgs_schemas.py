"""The committed JSON Schemas (docs/schemas) are what the payload classes generate, every payload class is in
the registry, and a schema accepts exactly what its class accepts, but for the cross-field rules it names."""
from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from jsonschema import Draft202012Validator

from aliquot_msgs_py import payloads, schemas
from aliquot_msgs_py.payloads import PAYLOADS, Payload, PayloadError, Spec

DOCS = Path(__file__).resolve().parents[4] / "docs" / "schemas"


def all_payload_classes() -> set[type[Payload]]:
    out, todo = set(), list(Payload.__subclasses__())
    while todo:
        c = todo.pop()
        out.add(c)
        todo += c.__subclasses__()
    return {c for c in out if c.__module__ == payloads.__name__}


def test_every_payload_class_is_in_the_registry():
    assert all_payload_classes() == set(PAYLOADS.values())
    assert payloads.Contacts in PAYLOADS.values() and payloads.ProtectiveStop in PAYLOADS.values()


def test_committed_schemas_match_the_code():
    want = schemas.documents()
    have = {p.name: p.read_text(encoding="utf-8") for p in DOCS.glob("*.json")}
    stale = sorted(n for n in want if have.get(n) != want[n])
    extra = sorted(set(have) - set(want))
    assert not stale and not extra, (f"docs/schemas is out of date (stale {stale}, extra {extra}): run "
                                     "`python -m aliquot_msgs_py.schemas`")


@pytest.mark.parametrize("cls", sorted(PAYLOADS.values(), key=lambda c: c.NAME), ids=lambda c: c.NAME)
def test_schema_is_valid_and_lists_every_field(cls):
    doc = schemas.json_schema(cls)
    Draft202012Validator.check_schema(doc)
    assert set(doc["properties"]) == {"schema"} | {f.name for f in dataclasses.fields(cls)}
    assert set(doc["required"]) == {"schema"} | {k for k, s in cls.SPECS.items() if s.required}


EXAMPLES = {
    "TubePhotographed": dict(tube_id="T1", stamp_s=1.0, levels_m=[0.06, 0.03, 0.01], aliquot_count=3,
                             aliquot_volume_m3=2e-7),
    "TipInstalled": dict(stamp_s=1.0, position_m=[0.1, 0.2, -0.9]),
    "Rejection": dict(stamp_s=1.0, node="/aliquot/x", topic="/aliquot/y", reason="bad"),
    "InteractionPlan": dict(stamp_s=1.0, tube_id="T1", mode="motion", t_meet_s=3.0, point_m=[0.1, 0.4, -0.9],
                            predicted_delay_s=2.0, saved_s=0.8, peak_speed_mps=0.3),
    "Scenario": dict(stamp_s=1.0, scenario="dosing", aubo_carrying="tube"),
    "RobotStatus": dict(robot="aubo", stamp_s=1.0, state="FAULT", enabled=False, connected=True, fault="lost"),
    "ProtectiveStop": dict(stamp_s=1.0, source="contact_monitor", reason="separation 4 mm < 10 mm",
                           separation_m=0.004),
    "Contacts": dict(stamp_s=1.0, contacts=0, samples=12, in_contact=False, min_gap_m=0.05,
                     min_at={"delta_link": "arm1", "aubo_link": "wrist3", "gap_m": 0.05}),
}


@pytest.mark.parametrize("cls", sorted(PAYLOADS.values(), key=lambda c: c.NAME), ids=lambda c: c.NAME)
def test_what_the_code_sends_is_schema_valid(cls):
    msg = json.loads(cls(**EXAMPLES[cls.NAME]).to_json())
    Draft202012Validator(schemas.json_schema(cls)).validate(msg)


def value_for(s: Spec) -> st.SearchStrategy:
    """A value that the spec may accept or refuse (near and beyond its bounds, wrong types, null)."""
    lo = -1e3 if s.lo is None else s.lo - 1.0
    hi = 1e3 if s.hi is None else s.hi + 1.0
    num = st.floats(lo, hi, allow_nan=False, allow_infinity=False)
    wrong = st.one_of(st.none(), st.text(max_size=3), st.booleans())
    k = s.kind
    if k == "str":
        good = st.text(max_size=(s.max_len or 60) + 2)
    elif k == "enum":
        good = st.sampled_from(list(s.choices) + ["bogus"])
    elif k == "bool":
        good = st.one_of(st.booleans(), st.integers(0, 1))
    elif k == "int":
        good = st.one_of(st.integers(int(lo) - 1, int(hi) + 1), num)
    elif k == "float":
        good = st.one_of(num, st.integers(-5, 5))
    elif k in ("vec3", "floats"):
        good = st.lists(num, max_size=(s.max_len or 3) + 1)
    elif k == "strs":
        good = st.lists(st.text(max_size=4), max_size=3)
    else:
        good = st.dictionaries(st.text(max_size=4), st.integers(), max_size=3)
    return st.one_of(good, good, good, wrong)


@st.composite
def candidate(draw):
    cls = draw(st.sampled_from(sorted(PAYLOADS.values(), key=lambda c: c.NAME)))
    d = {"schema": cls.schema()}
    base = EXAMPLES[cls.NAME]
    for name, spec in cls.SPECS.items():
        choice = draw(st.sampled_from(["keep"] * 8 + ["draw", "draw", "omit"]))  # mostly one change at a time
        if choice == "omit":
            continue
        if choice == "keep" and name in base:
            d[name] = base[name]
        elif choice != "keep":
            d[name] = draw(value_for(spec))
    return cls, d


@settings(max_examples=600, deadline=None)
@given(candidate())
def test_the_schema_accepts_what_the_class_accepts(c):
    cls, d = c
    schema_ok = Draft202012Validator(schemas.json_schema(cls)).is_valid(d)
    try:
        cls.from_dict(d)
        class_ok, reason = True, ""
    except PayloadError as exc:
        class_ok, reason = False, str(exc)
    if class_ok:
        assert schema_ok, f"the class accepts {d} but its schema refuses it"
    elif schema_ok:
        # Only a cross-field rule (named in the schema's description) may refuse a schema-valid payload.
        assert cls.NAME in schemas.RULES, f"{cls.NAME}: schema-valid {d} refused by the class: {reason}"


def test_writing_twice_gives_the_same_files(tmp_path):
    schemas.write(tmp_path)
    first = {p.name: p.read_text() for p in tmp_path.iterdir()}
    (tmp_path / "Old.v1.schema.json").write_text("{}")
    schemas.write(tmp_path)
    assert {p.name: p.read_text() for p in tmp_path.iterdir()} == first
