"""JSON payload contracts carried in std_msgs/String: classes, validation, encode/decode (docs/interfaces.md).

Every payload is a JSON object with a `schema` field "aliquot/<Name>/<version>". Validation happens on
construction and on decoding, and a refusal raises PayloadError with a reason a person can act on.
Units are SI: metres, seconds, cubic metres; times are ROS times in seconds (float).
"""
from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

MAX_TEXT = 2000


class PayloadError(ValueError):
    """A payload was refused; str(err) is the reason (missing field, wrong type, NaN, out of range, ...)."""


@dataclass(frozen=True)
class Spec:
    """Constraints of one field: kind is str|float|int|bool|vec3|floats|strs|dict|enum."""

    kind: str
    required: bool = True
    lo: float | None = None
    hi: float | None = None
    choices: tuple[Any, ...] = ()
    nullable: bool = False
    min_len: int = 0
    max_len: int | None = None


def _is_num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _check_range(name: str, v: float, s: Spec) -> None:
    if not math.isfinite(v):
        raise PayloadError(f"{name}: must be a finite number, got {v}")
    if s.lo is not None and v < s.lo:
        raise PayloadError(f"{name}: {v} is below the minimum {s.lo}")
    if s.hi is not None and v > s.hi:
        raise PayloadError(f"{name}: {v} is above the maximum {s.hi}")


def _coerce(name: str, v: Any, s: Spec) -> Any:
    """Check v against s and return its canonical form (floats as float, vectors as lists)."""
    if v is None:
        if s.nullable:
            return None
        raise PayloadError(f"{name}: must not be null")
    k = s.kind
    if k == "str":
        if not isinstance(v, str):
            raise PayloadError(f"{name}: expected a string, got {type(v).__name__}")
        if len(v) < s.min_len:
            raise PayloadError(f"{name}: must not be empty" if s.min_len == 1 else f"{name}: too short")
        if s.max_len is not None and len(v) > s.max_len:
            raise PayloadError(f"{name}: longer than {s.max_len} characters")
        return v
    if k == "enum":
        if v not in s.choices:
            raise PayloadError(f"{name}: {v!r} is not one of {list(s.choices)}")
        return v
    if k == "bool":
        if not isinstance(v, bool):
            raise PayloadError(f"{name}: expected true or false, got {type(v).__name__}")
        return v
    if k == "int":
        if isinstance(v, bool) or not isinstance(v, int):
            if isinstance(v, float) and v.is_integer():
                v = int(v)
            else:
                raise PayloadError(f"{name}: expected an integer, got {v!r}")
        _check_range(name, float(v), s)
        return int(v)
    if k == "float":
        if not _is_num(v):
            raise PayloadError(f"{name}: expected a number, got {type(v).__name__}")
        _check_range(name, float(v), s)
        return float(v)
    if k in ("vec3", "floats"):
        if not isinstance(v, (list, tuple)):
            raise PayloadError(f"{name}: expected a list of numbers, got {type(v).__name__}")
        n = len(v)
        if k == "vec3" and n != 3:
            raise PayloadError(f"{name}: expected [x, y, z] (3 numbers), got {n}")
        if n < s.min_len or (s.max_len is not None and n > s.max_len):
            raise PayloadError(f"{name}: expected {s.min_len}..{s.max_len} numbers, got {n}")
        out = []
        for i, x in enumerate(v):
            if not _is_num(x):
                raise PayloadError(f"{name}[{i}]: expected a number, got {type(x).__name__}")
            _check_range(f"{name}[{i}]", float(x), s)
            out.append(float(x))
        return out
    if k == "strs":
        if not isinstance(v, (list, tuple)) or not all(isinstance(x, str) for x in v):
            raise PayloadError(f"{name}: expected a list of strings")
        return list(v)
    if k == "dict":
        if not isinstance(v, dict):
            raise PayloadError(f"{name}: expected an object, got {type(v).__name__}")
        try:
            json.dumps(v, allow_nan=False)
        except (TypeError, ValueError) as exc:
            raise PayloadError(f"{name}: not plain JSON ({exc})") from None
        return dict(v)
    raise AssertionError(f"unknown spec kind {k}")


class Payload:
    """Base of the payload dataclasses: SPECS holds each field's constraints, SCHEMA its wire name."""

    NAME: ClassVar[str] = ""
    VERSION: ClassVar[int] = 1
    SPECS: ClassVar[dict[str, Spec]] = {}

    @classmethod
    def schema(cls) -> str:
        """The `schema` string, e.g. 'aliquot/TubePhotographed/1'."""
        return f"aliquot/{cls.NAME}/{cls.VERSION}"

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            spec = self.SPECS[f.name]
            object.__setattr__(self, f.name, _coerce(f.name, getattr(self, f.name), spec))
        self._check()

    def _check(self) -> None:
        """Cross-field rules of a payload (override)."""

    def to_dict(self) -> dict[str, Any]:
        """The JSON object, schema first."""
        d = {"schema": self.schema()}
        d.update({f.name: getattr(self, f.name) for f in dataclasses.fields(self)})
        return d

    def to_json(self) -> str:
        """Compact JSON text (NaN can never appear: it is refused on construction)."""
        return json.dumps(self.to_dict(), separators=(",", ":"), allow_nan=False)

    @classmethod
    def from_dict(cls, d: Any):
        """Validate a decoded JSON object and build the payload; raises PayloadError."""
        if not isinstance(d, dict):
            raise PayloadError(f"expected a JSON object, got {type(d).__name__}")
        schema = d.get("schema")
        if schema is None:
            raise PayloadError("missing field 'schema'")
        if schema != cls.schema():
            raise PayloadError(f"unknown schema {schema!r}; this decoder reads {cls.schema()!r}")
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = set(d) - names - {"schema"}
        if unknown:
            raise PayloadError(f"unknown field(s) {sorted(unknown)} for {cls.schema()}")
        kwargs = {}
        for f in dataclasses.fields(cls):
            if f.name in d:
                kwargs[f.name] = d[f.name]
            elif cls.SPECS[f.name].required:
                raise PayloadError(f"missing field '{f.name}'")
        try:
            return cls(**kwargs)
        except TypeError as exc:  # a required dataclass argument without a default
            raise PayloadError(str(exc)) from None

    @classmethod
    def from_json(cls, text: str | bytes):
        """Decode JSON text into this payload class; raises PayloadError."""
        return cls.from_dict(_loads(text))

    def to_msg(self):
        """As std_msgs/msg/String."""
        from std_msgs.msg import String

        return String(data=self.to_json())

    @classmethod
    def from_msg(cls, msg):
        """From std_msgs/msg/String; raises PayloadError."""
        return cls.from_json(msg.data)


def _loads(text: str | bytes) -> Any:
    if isinstance(text, bytes):
        try:
            text = text.decode("utf-8")
        except UnicodeDecodeError:
            raise PayloadError("payload is not UTF-8 text") from None
    if not isinstance(text, str):
        raise PayloadError(f"expected JSON text, got {type(text).__name__}")

    def no_constants(c: str):
        raise PayloadError(f"{c} is not allowed in a payload: every number must be finite")

    try:
        return json.loads(text, parse_constant=no_constants)
    except json.JSONDecodeError as exc:
        raise PayloadError(f"bad JSON: {exc.msg} at line {exc.lineno} column {exc.colno}") from None


_T = Spec("float", lo=0.0)
_VEC = Spec("vec3", lo=-10.0, hi=10.0)


@dataclass(frozen=True)
class TubePhotographed(Payload):
    """Vision result for a tube at the photography point.

    levels_m: heights of the liquid surface and the fraction boundaries above the tube bottom [m], surface first,
    strictly decreasing; the delta aspirates between levels_m[0] and levels_m[-1].
    """

    NAME: ClassVar[str] = "TubePhotographed"
    SPECS: ClassVar[dict[str, Spec]] = {
        "tube_id": Spec("str", min_len=1, max_len=64),
        "stamp_s": _T,
        "levels_m": Spec("floats", lo=0.0, hi=0.25, min_len=2, max_len=8),
        "aliquot_count": Spec("int", lo=0, hi=96),
        "aliquot_volume_m3": Spec("float", lo=0.0, hi=1e-5),
        "photo_point_m": Spec("vec3", required=False, nullable=True, lo=-10.0, hi=10.0),
    }
    tube_id: str
    stamp_s: float
    levels_m: list[float]
    aliquot_count: int
    aliquot_volume_m3: float
    photo_point_m: list[float] | None = None

    def _check(self) -> None:
        lv = self.levels_m
        for i in range(1, len(lv)):
            if not lv[i] < lv[i - 1]:
                raise PayloadError(
                    f"levels_m out of order: levels_m[{i}] = {lv[i]} must be below levels_m[{i-1}] = {lv[i-1]}"
                    " (surface first, then each boundary lower down)")
        if self.aliquot_count > 0 and self.aliquot_volume_m3 <= 0.0:
            raise PayloadError("aliquot_volume_m3 must be > 0 when aliquot_count > 0")


@dataclass(frozen=True)
class TipInstalled(Payload):
    """The delta has a fresh tip: where (position_m in `cell`) and when (stamp_s)."""

    NAME: ClassVar[str] = "TipInstalled"
    SPECS: ClassVar[dict[str, Spec]] = {
        "stamp_s": _T,
        "position_m": _VEC,
        "tip_id": Spec("str", required=False, max_len=64),
        "tube_id": Spec("str", required=False, nullable=True, max_len=64),
    }
    stamp_s: float
    position_m: list[float]
    tip_id: str = ""
    tube_id: str | None = None


@dataclass(frozen=True)
class Rejection(Payload):
    """An input that was refused, and why (the HMI shows `reason`)."""

    NAME: ClassVar[str] = "Rejection"
    SPECS: ClassVar[dict[str, Spec]] = {
        "stamp_s": _T,
        "node": Spec("str", max_len=256),
        "topic": Spec("str", max_len=256),
        "reason": Spec("str", min_len=1, max_len=MAX_TEXT),
        "payload": Spec("str", required=False, max_len=MAX_TEXT),
    }
    stamp_s: float
    node: str
    topic: str
    reason: str
    payload: str = ""

    @classmethod
    def about(cls, stamp_s: float, node: str, topic: str, reason: str, payload: Any = "") -> Rejection:
        """A rejection with the offending payload shown as text, truncated to fit."""
        text = payload if isinstance(payload, str) else repr(payload)
        return cls(stamp_s=stamp_s, node=node, topic=topic, reason=reason[:MAX_TEXT], payload=text[:MAX_TEXT])


MODES = ("photo", "stop", "motion")


@dataclass(frozen=True)
class InteractionPlan(Payload):
    """Where and when the robots meet: mode photo|stop|motion, meeting time and point, delay, time saved."""

    NAME: ClassVar[str] = "InteractionPlan"
    SPECS: ClassVar[dict[str, Spec]] = {
        "stamp_s": _T,
        "tube_id": Spec("str", min_len=1, max_len=64),
        "mode": Spec("enum", choices=MODES),
        "t_meet_s": _T,
        "point_m": _VEC,
        "frame_id": Spec("enum", choices=("cell",)),
        "predicted_delay_s": Spec("float", lo=-1e6, hi=1e6),
        "saved_s": Spec("float", lo=-1e6, hi=1e6),
        "peak_speed_mps": Spec("float", lo=0.0, hi=10.0),
        "inputs": Spec("dict", required=False),
    }
    stamp_s: float
    tube_id: str
    mode: str
    t_meet_s: float
    point_m: list[float]
    predicted_delay_s: float
    saved_s: float
    peak_speed_mps: float
    frame_id: str = "cell"
    inputs: dict = field(default_factory=dict)


SCENARIOS = ("home", "dosing", "interaction")
CARRYING = (None, "rack", "tube")


@dataclass(frozen=True)
class Scenario(Payload):
    """The active zone scenario (Section 4.4) and what the AUBO carries (orientation limit Eq. 16/17)."""

    NAME: ClassVar[str] = "Scenario"
    SPECS: ClassVar[dict[str, Spec]] = {
        "stamp_s": _T,
        "scenario": Spec("enum", choices=SCENARIOS),
        "aubo_carrying": Spec("enum", required=False, choices=CARRYING, nullable=True),
        "reason": Spec("str", required=False, max_len=MAX_TEXT),
    }
    stamp_s: float
    scenario: str
    aubo_carrying: str | None = None
    reason: str = ""


STATES = ("UNCONFIGURED", "INACTIVE", "DISABLED", "IDLE", "MOVING", "FAULT")
RESULTS = ("none", "succeeded", "refused", "aborted", "stopped")


@dataclass(frozen=True)
class RobotStatus(Payload):
    """A driver's state: lifecycle/arming state, measured joints and pose, the running and the last command."""

    NAME: ClassVar[str] = "RobotStatus"
    SPECS: ClassVar[dict[str, Spec]] = {
        "robot": Spec("enum", choices=("delta", "aubo")),
        "stamp_s": _T,
        "state": Spec("enum", choices=STATES),
        "enabled": Spec("bool"),
        "connected": Spec("bool"),
        "joint_names": Spec("strs", required=False),
        "joint_positions_rad": Spec("floats", required=False, lo=-100.0, hi=100.0),
        "pose_m": Spec("vec3", required=False, nullable=True, lo=-10.0, hi=10.0),
        "active_command": Spec("str", required=False, nullable=True, max_len=64),
        "last_command": Spec("str", required=False, nullable=True, max_len=64),
        "last_result": Spec("enum", required=False, choices=RESULTS),
        "last_reason": Spec("str", required=False, max_len=MAX_TEXT),
        "fault": Spec("str", required=False, nullable=True, max_len=MAX_TEXT),
        "scenario": Spec("enum", required=False, choices=(None, *SCENARIOS), nullable=True),
        "carrying": Spec("enum", required=False, choices=CARRYING, nullable=True),
        "extra": Spec("dict", required=False),
    }
    robot: str
    stamp_s: float
    state: str
    enabled: bool
    connected: bool
    joint_names: list[str] = field(default_factory=list)
    joint_positions_rad: list[float] = field(default_factory=list)
    pose_m: list[float] | None = None
    active_command: str | None = None
    last_command: str | None = None
    last_result: str = "none"
    last_reason: str = ""
    fault: str | None = None
    scenario: str | None = None
    carrying: str | None = None
    extra: dict = field(default_factory=dict)

    def _check(self) -> None:
        if self.joint_positions_rad and len(self.joint_positions_rad) != len(self.joint_names):
            raise PayloadError("joint_positions_rad and joint_names differ in length")
        if self.state == "FAULT" and not self.fault:
            raise PayloadError("state FAULT needs a fault reason")


@dataclass(frozen=True)
class ProtectiveStop(Payload):
    """A protective stop of both robots (the contact monitor's interlock): every driver stops its robot and
    latches a fault that only an explicit enable clears."""

    NAME: ClassVar[str] = "ProtectiveStop"
    SPECS: ClassVar[dict[str, Spec]] = {
        "stamp_s": _T,
        "source": Spec("str", max_len=64),
        "reason": Spec("str", max_len=MAX_TEXT),
        "separation_m": Spec("float", required=False, nullable=True, lo=-10.0, hi=10.0),
    }
    stamp_s: float
    source: str
    reason: str
    separation_m: float | None = None


@dataclass(frozen=True)
class Contacts(Payload):
    """The contact monitor's count of contacts between the two robots' links (a contact: gap < 0, counted once
    per episode), the joint-state samples checked, and the least gap seen [m] with the two links it was between
    (min_at: {delta_link, aubo_link, gap_m})."""

    NAME: ClassVar[str] = "Contacts"
    SPECS: ClassVar[dict[str, Spec]] = {
        "stamp_s": _T,
        "contacts": Spec("int", lo=0),
        "samples": Spec("int", lo=0),
        "in_contact": Spec("bool"),
        "min_gap_m": Spec("float", required=False, nullable=True, lo=-10.0, hi=10.0),
        "min_at": Spec("dict", required=False, nullable=True),
        "bad_samples": Spec("int", required=False, lo=0),
    }
    stamp_s: float
    contacts: int
    samples: int
    in_contact: bool
    min_gap_m: float | None = None
    min_at: dict | None = None
    bad_samples: int = 0


PAYLOADS: dict[str, type[Payload]] = {
    c.schema(): c for c in (TubePhotographed, TipInstalled, Rejection, InteractionPlan, Scenario, RobotStatus,
                             ProtectiveStop, Contacts)
}


def decode(text: str | bytes) -> Payload:
    """Decode any payload by its `schema` field; raises PayloadError (bad JSON, unknown schema, invalid field)."""
    d = _loads(text)
    if not isinstance(d, dict):
        raise PayloadError(f"expected a JSON object, got {type(d).__name__}")
    schema = d.get("schema")
    if schema is None:
        raise PayloadError("missing field 'schema'")
    cls = PAYLOADS.get(schema) if isinstance(schema, str) else None
    if cls is None:
        raise PayloadError(f"unknown schema {schema!r}; known: {sorted(PAYLOADS)}")
    return cls.from_dict(d)


def stamp_to_s(stamp) -> float:
    """builtin_interfaces/Time → seconds (float)."""
    return float(stamp.sec) + float(stamp.nanosec) * 1e-9


def s_to_stamp(t: float):
    """Seconds (float) → builtin_interfaces/Time."""
    from builtin_interfaces.msg import Time

    sec = math.floor(t)
    ns = int(round((t - sec) * 1e9))
    if ns >= 1_000_000_000:
        sec, ns = sec + 1, ns - 1_000_000_000
    return Time(sec=int(sec), nanosec=ns)


def command_id(stamp) -> str:
    """The id of a motion in RobotStatus: its header.stamp as 'sec.nanosec' (nanosec zero-padded to 9)."""
    return f"{int(stamp.sec)}.{int(stamp.nanosec):09d}"
