"""The delta controller's Modbus register map (config/delta_modbus.yaml), shared by the client and the emulator.

Pure Python: loads and validates the site file, and encodes/decodes engineering values (SI, rad) to and
from 16-bit registers, so the driver and the emulator read the same definitions.
"""
from __future__ import annotations

import math
import os
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

TABLES = ("holding", "input", "coil", "discrete")
SUPPORTED_TABLES = ("holding", "input")
TYPES = {"bool": 1, "u16": 1, "i16": 1, "u32": 2, "i32": 2, "f32": 2}
REQUIRED_ROLES = (
    "enable", "alarm_reset", "stop", "targets", "start", "heartbeat", "status_enabled", "status_moving",
    "status_in_position", "status_alarm", "alarm_code", "actuals", "start_ack", "device_heartbeat",
)


class RegisterMapError(ValueError):
    """The register map file is missing, malformed, or inconsistent."""


@dataclass(frozen=True)
class Point:
    """One data point: where it lives on the wire and how raw registers map to its value (value = raw*scale+offset)."""

    name: str
    table: str
    address: int
    type: str
    access: str = "r"
    bit: int | None = None
    word_order: str = "big"
    scale: float = 1.0
    offset: float = 0.0
    unit: str = ""
    placeholder: bool = True

    @property
    def count(self) -> int:
        """Registers occupied."""
        return TYPES[self.type]

    @property
    def writable(self) -> bool:
        return "w" in self.access

    def encode(self, value: float) -> list[int]:
        """Registers for an engineering value; raises RegisterMapError when it does not fit the type."""
        if self.type == "bool":
            raise RegisterMapError(f"{self.name}: bit points are read-only here")
        if not math.isfinite(float(value)):
            raise RegisterMapError(f"{self.name}: value {value!r} is not finite")
        raw = (float(value) - self.offset) / self.scale
        if self.type == "f32":
            regs = list(struct.unpack(">HH", struct.pack(">f", raw)))
        else:
            iraw = int(round(raw))
            lo, hi = {"u16": (0, 0xFFFF), "i16": (-0x8000, 0x7FFF), "u32": (0, 0xFFFFFFFF),
                      "i32": (-0x80000000, 0x7FFFFFFF)}[self.type]
            if not lo <= iraw <= hi:
                raise RegisterMapError(f"{self.name}: value {value!r} out of range for {self.type}")
            if self.count == 1:
                return [iraw & 0xFFFF]
            regs = list(struct.unpack(">HH", struct.pack(">I", iraw & 0xFFFFFFFF)))
        return regs if self.word_order == "big" else regs[::-1]

    def decode(self, regs: list[int]) -> float:
        """Engineering value from this point's registers (bool points give 0.0/1.0)."""
        if len(regs) != self.count:
            raise RegisterMapError(f"{self.name}: expected {self.count} registers, got {len(regs)}")
        if self.type == "bool":
            return float((regs[0] >> (self.bit or 0)) & 1)
        if self.count == 2:
            hi, lo = regs if self.word_order == "big" else regs[::-1]
            packed = struct.pack(">HH", hi & 0xFFFF, lo & 0xFFFF)
            raw = {"u32": ">I", "i32": ">i", "f32": ">f"}[self.type]
            val = struct.unpack(raw, packed)[0]
        else:
            val = regs[0] & 0xFFFF
            if self.type == "i16" and val >= 0x8000:
                val -= 0x10000
        return val * self.scale + self.offset


@dataclass(frozen=True)
class Link:
    """Transport settings of the Modbus link."""

    transport: str = "rtu"
    serial_port: str = "/dev/ttyUSB0"
    baudrate: int = 115200
    parity: str = "N"
    stopbits: int = 1
    bytesize: int = 8
    host: str = "127.0.0.1"
    tcp_port: int = 502
    unit_id: int = 1
    timeout_s: float = 0.1
    retries: int = 1
    inter_request_delay_s: float = 0.0
    max_registers_per_read: int = 60
    address_base: int = 0

    @property
    def char_bits(self) -> int:
        """Bits per character on the serial line (start + data + parity + stop)."""
        return 1 + self.bytesize + (0 if self.parity == "N" else 1) + self.stopbits


@dataclass(frozen=True)
class DeviceParams:
    """The emulated device's servo parameters (emulator and sim backend only)."""

    joint_min_rad: float | None = None  # None: cell.yaml's delta joint limits
    joint_max_rad: float | None = None
    max_speed_rad_s: float = 4.0
    max_accel_rad_s2: float = 40.0
    watchdog_s: float = 0.5
    tick_hz: float = 500.0
    initial_theta_rad: tuple[float, float, float] | None = None
    initial_platform_m: tuple[float, float, float] | None = (0.0, 0.0, -0.575)

    def initial_theta(self, delta_geometry=None) -> tuple[float, float, float]:
        """Power-on joint angles [rad]: given, or the IK of initial_platform_m (needs the cell's geometry)."""
        if self.initial_theta_rad is not None:
            return self.initial_theta_rad
        if self.initial_platform_m is None or delta_geometry is None:
            raise RegisterMapError("device: give initial_theta_rad, or initial_platform_m and the cell geometry")
        import numpy as np

        from aliquot_planner.kinematics import delta as dk

        th, ok = dk.ik(np.asarray(self.initial_platform_m, dtype=float), delta_geometry)
        if not ok:
            raise RegisterMapError(f"device.initial_platform_m {list(self.initial_platform_m)} is unreachable")
        return tuple(float(v) for v in th)


@dataclass(frozen=True)
class RegisterMap:
    """Points by name, the roles bound to them, link settings, alarm texts and device parameters."""

    points: dict[str, Point]
    roles: dict[str, Any]
    link: Link
    device: DeviceParams
    alarm_codes: dict[int, str] = field(default_factory=dict)
    path: Path | None = None

    def role(self, name: str) -> Point:
        """The single point bound to a role."""
        return self.points[self.roles[name]]

    def role_points(self, name: str) -> list[Point]:
        """The points bound to a list role (targets, actuals)."""
        return [self.points[n] for n in self.roles[name]]

    def table_span(self, table: str) -> tuple[int, int]:
        """(first address, register count) covering every point of a table."""
        pts = [p for p in self.points.values() if p.table == table]
        if not pts:
            return 0, 0
        lo = min(p.address for p in pts)
        hi = max(p.address + p.count for p in pts)
        return lo, hi - lo

    def block(self, names: list[str]) -> tuple[str, int, int]:
        """(table, start, count) of the smallest contiguous range covering the named points."""
        pts = [self.points[n] for n in names]
        tables = {p.table for p in pts}
        if len(tables) != 1:
            raise RegisterMapError(f"points {names} span several tables {sorted(tables)}")
        start = min(p.address for p in pts)
        end = max(p.address + p.count for p in pts)
        return tables.pop(), start, end - start

    def encode_block(self, values: dict[str, float]) -> tuple[int, list[int]]:
        """(start, registers) for one write of the named points; they must tile a gap-free range."""
        names = list(values)
        table, start, count = self.block(names)
        if table != "holding":
            raise RegisterMapError(f"only holding registers are writable, not {table}")
        regs: list[int | None] = [None] * count
        for n, v in values.items():
            p = self.points[n]
            if not p.writable:
                raise RegisterMapError(f"{n} is not writable (access {p.access})")
            for i, r in enumerate(p.encode(v)):
                regs[p.address - start + i] = r
        if any(r is None for r in regs):
            raise RegisterMapError(f"points {names} leave gaps in {start}..{start + count - 1}")
        return start, [int(r) for r in regs]  # type: ignore[arg-type]

    def decode_block(self, table: str, start: int, regs: list[int], names: list[str]) -> dict[str, float]:
        """Values of the named points from registers read starting at `start` of `table`."""
        out = {}
        for n in names:
            p = self.points[n]
            if p.table != table or p.address < start or p.address + p.count > start + len(regs):
                raise RegisterMapError(f"{n} is not inside {table} {start}..{start + len(regs) - 1}")
            i = p.address - start
            out[n] = p.decode(regs[i:i + p.count])
        return out


def default_map_path() -> Path:
    """config/delta_modbus.yaml of the checkout (ALIQUOT_ROOT or found upward from this file)."""
    env = os.environ.get("ALIQUOT_ROOT")
    if env:
        return Path(env) / "config" / "delta_modbus.yaml"
    here = Path(__file__).resolve()
    for parent in here.parents:
        cand = parent / "config" / "delta_modbus.yaml"
        if cand.is_file():
            return cand
    return Path.cwd() / "config" / "delta_modbus.yaml"


def _point(name: str, d: dict, base: int) -> Point:
    if not isinstance(d, dict):
        raise RegisterMapError(f"point {name}: expected a mapping")
    unknown = set(d) - {"table", "address", "type", "access", "bit", "word_order", "scale", "offset", "unit",
                        "placeholder", "min", "max"}
    if unknown:
        raise RegisterMapError(f"point {name}: unknown keys {sorted(unknown)}")
    table = d.get("table")
    if table not in TABLES:
        raise RegisterMapError(f"point {name}: table must be one of {TABLES}, got {table!r}")
    if table not in SUPPORTED_TABLES:
        raise RegisterMapError(f"point {name}: table {table} is not used by this driver ({SUPPORTED_TABLES})")
    typ = d.get("type")
    if typ not in TYPES:
        raise RegisterMapError(f"point {name}: type must be one of {sorted(TYPES)}, got {typ!r}")
    addr = d.get("address")
    if isinstance(addr, bool) or not isinstance(addr, int) or not base <= addr <= 0xFFFF + base:
        raise RegisterMapError(f"point {name}: address must be an integer in {base}..{0xFFFF + base}")
    access = d.get("access", "r")
    if access not in ("r", "w", "rw"):
        raise RegisterMapError(f"point {name}: access must be r, w or rw")
    if table == "input" and "w" in access:
        raise RegisterMapError(f"point {name}: input registers are read-only")
    bit = d.get("bit")
    if typ == "bool":
        if not isinstance(bit, int) or not 0 <= bit <= 15:
            raise RegisterMapError(f"point {name}: a bool point needs bit 0..15")
        if "w" in access:
            raise RegisterMapError(f"point {name}: bit points are read-only in this driver")
    word_order = d.get("word_order", "big")
    if word_order not in ("big", "little"):
        raise RegisterMapError(f"point {name}: word_order must be big or little")
    scale = float(d.get("scale", 1.0))
    if not math.isfinite(scale) or scale == 0.0:
        raise RegisterMapError(f"point {name}: scale must be finite and non-zero")
    return Point(name=name, table=table, address=addr - base, type=typ, access=access, bit=bit,
                 word_order=word_order, scale=scale, offset=float(d.get("offset", 0.0)),
                 unit=str(d.get("unit", "")), placeholder=bool(d.get("placeholder", True)))


def parse_register_map(raw: dict, path: Path | None = None) -> RegisterMap:
    """Validate a register-map mapping (the YAML document) into a RegisterMap."""
    if not isinstance(raw, dict):
        raise RegisterMapError("register map: top level must be a mapping")
    link_raw = dict(raw.get("link") or {})
    try:
        link = Link(**link_raw)
    except TypeError as exc:
        raise RegisterMapError(f"link: {exc}") from None
    if link.transport not in ("rtu", "tcp"):
        raise RegisterMapError("link.transport must be rtu or tcp")
    if not 1 <= link.unit_id <= 247:
        raise RegisterMapError("link.unit_id must be in 1..247")
    if link.address_base not in (0, 1):
        raise RegisterMapError("link.address_base must be 0 or 1")
    if link.timeout_s <= 0 or link.retries < 0:
        raise RegisterMapError("link.timeout_s must be > 0 and link.retries >= 0")
    pts_raw = raw.get("points") or {}
    if not isinstance(pts_raw, dict) or not pts_raw:
        raise RegisterMapError("points: expected a non-empty mapping")
    points = {n: _point(n, d, link.address_base) for n, d in pts_raw.items()}
    # Overlaps inside a table (bit points may share their word).
    used: dict[tuple[str, int], str] = {}
    for p in points.values():
        for a in range(p.address, p.address + p.count):
            other = used.get((p.table, a))
            if other is not None and not (p.type == "bool" and points[other].type == "bool"):
                raise RegisterMapError(f"points {other} and {p.name} overlap at {p.table} {a}")
            used[(p.table, a)] = p.name
    roles = dict(raw.get("roles") or {})
    missing = [r for r in REQUIRED_ROLES if r not in roles]
    if missing:
        raise RegisterMapError(f"roles: missing {missing}")
    for r, v in roles.items():
        for n in (v if isinstance(v, list) else [v]):
            if n not in points:
                raise RegisterMapError(f"role {r}: unknown point {n!r}")
    for r in ("targets", "actuals"):
        if not isinstance(roles[r], list) or len(roles[r]) != 3:
            raise RegisterMapError(f"role {r}: expected a list of 3 points (theta1..theta3)")
    for r in ("enable", "alarm_reset", "stop", "start", "heartbeat", *roles["targets"]):
        name = roles[r] if r in roles else r
        if not points[name].writable or points[name].table != "holding":
            raise RegisterMapError(f"role {r}: point {name} must be a writable holding register")
    dev_raw = dict(raw.get("device") or {})
    for key in ("initial_theta_rad", "initial_platform_m"):
        if dev_raw.get(key) is not None:
            if len(dev_raw[key]) != 3:
                raise RegisterMapError(f"device.{key}: expected 3 numbers")
            dev_raw[key] = tuple(float(v) for v in dev_raw[key])
    try:
        device = DeviceParams(**dev_raw)
    except TypeError as exc:
        raise RegisterMapError(f"device: {exc}") from None
    alarms = {int(k): str(v) for k, v in (raw.get("alarm_codes") or {}).items()}
    rm = RegisterMap(points=points, roles=roles, link=link, device=device, alarm_codes=alarms, path=path)
    # The streaming write (targets + start + heartbeat) must be one contiguous holding block.
    rm.encode_block({**{n: 0.0 for n in roles["targets"]}, roles["start"]: 0, roles["heartbeat"]: 0})
    return rm


def load_register_map(path: str | os.PathLike | None = None) -> RegisterMap:
    """Read and validate config/delta_modbus.yaml (default: the checkout's)."""
    p = Path(path) if path else default_map_path()
    try:
        raw = yaml.safe_load(p.read_text())
    except FileNotFoundError:
        raise RegisterMapError(f"register map not found: {p}") from None
    except yaml.YAMLError as exc:
        raise RegisterMapError(f"{p}: invalid YAML: {exc}") from None
    return parse_register_map(raw, p)


def placeholder_points(rm: RegisterMap) -> list[str]:
    """Names of the points the driver uses (bound to a role) still marked placeholder: true."""
    used: list[str] = []
    for v in rm.roles.values():
        used += list(v) if isinstance(v, (list, tuple)) else [v]
    return sorted({n for n in used if rm.points[n].placeholder})


def check_placeholders(rm: RegisterMap, backend: str, accept: bool) -> str | None:
    """Refuse a modbus backend on a map with placeholder addresses unless accept (accept_placeholder_register_map).

    Returns None when the map is free of placeholders or the backend does not use it (sim), a warning to log
    when placeholders are accepted (the emulated cell, whose emulator reads the same map), and raises
    RegisterMapError otherwise: real hardware written at invented addresses is never tried by default.
    """
    if backend != "modbus":
        return None
    ph = placeholder_points(rm)
    if not ph:
        return None
    where = str(rm.path) if rm.path else "the register map"
    text = (f"{len(ph)} register-map point(s) in {where} are placeholders (placeholder: true): "
            f"{', '.join(ph)}")
    if accept:
        return text + "; accepted (accept_placeholder_register_map: true): only for the device emulator"
    raise RegisterMapError(text + ". Take every address from the GSK controller's manual and set placeholder: "
                           "false point by point; only the device emulator may run on placeholders "
                           "(accept_placeholder_register_map: true)")
