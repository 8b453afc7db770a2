"""Backend interface of the AUBO driver: what the ROS front needs from an arm, in the paper's joint convention.

Backends: `arcs` (our JSON-RPC client), `pyaubo_sdk` (AUBO's official SDK, optional) and `sim` (in-process
ArmModel). Angles at this interface are the paper's (aliquot_planner.kinematics.aubo, θ2 from the horizontal);
`JointMap` converts to the controller's zero (q_ctrl = sign * q_paper + offset). ARCS return codes are
classified once here: 0 ok, > 0 warning, 13 request ignored, < 0 error; none is swallowed.
"""
from __future__ import annotations

import abc
import time
from dataclasses import dataclass, field

import numpy as np

AUBO_ERROR_NAMES = {
    0: "AUBO_OK", 1: "AUBO_BAD_STATE", 2: "AUBO_QUEUE_FULL", 3: "AUBO_BUSY", 4: "AUBO_TIMEOUT",
    5: "AUBO_INVL_ARGUMENT", 6: "AUBO_NOT_IMPLETEMENT", 7: "AUBO_NO_ACCESS", 8: "AUBO_CONN_REFUSED",
    9: "AUBO_CONN_RESET", 10: "AUBO_INPROGRESS", 11: "AUBO_EIO", 12: "AUBO_NOBUFFS", 13: "AUBO_REQUEST_IGNORE",
    14: "AUBO_ALGORITHM_PLAN_FAILED", 15: "AUBO_VERSION_INCOMPAT", 16: "AUBO_DIMENSION_ERR",
    17: "AUBO_SINGULAR_ERR", 18: "AUBO_POS_BOUND_ERR", 19: "AUBO_INIT_POS_ERR", 20: "AUBO_ELP_SETTING_ERR",
    21: "AUBO_TRAJ_GEN_FAIL", 22: "AUBO_TRAJ_SELF_COLLISION", 100: "AUBO_INST_QUEUED",
    101: "AUBO_INTERNAL_ERR", 99999: "AUBO_ERR_UNKOWN",
}
#: Motion-call specific negative codes (motion_control.h).
MOTION_ERROR_TEXT = {-1: "robot mode is not Running", -4: "timeout", -5: "array shorter than the DOF"}
AUBO_REQUEST_IGNORE = 13

#: Modes in which the driver sends motion (as the official ROS 2 driver does).
MOTION_ROBOT_MODE = "Running"
MOTION_SAFETY_MODES = ("Normal", "ReducedMode")


def code_text(code: int, method: str = "") -> str:
    """Human-readable ARCS return code, e.g. '-1 (robot mode is not Running)'."""
    if method.endswith(("moveJoint", "moveLine")) and code in MOTION_ERROR_TEXT:
        return f"{code} ({MOTION_ERROR_TEXT[code]})"
    name = AUBO_ERROR_NAMES.get(abs(code), "unknown code")
    return f"{code} ({name}{' warning' if code > 0 else ''})"


class BackendError(Exception):
    """A backend failure that must FAULT the driver: lost link, timeout, error return (< 0), bad reply."""

    def __init__(self, message: str, code: int | None = None, method: str | None = None) -> None:
        super().__init__(message)
        self.code, self.method = code, method


class ConnectionLostError(BackendError):
    """The link to the controller is down."""


class CommandNotExecuted(Exception):
    """The controller answered a command with a warning (> 0) or 'request ignored' (13): nothing was done."""

    def __init__(self, method: str, code: int) -> None:
        super().__init__(f"{method} returned {code_text(code, method)}")
        self.method, self.code = method, code


def check_code(method: str, code) -> int:
    """Raise for a non-zero ARCS return: BackendError below 0, CommandNotExecuted above (13 included)."""
    if isinstance(code, bool) or not isinstance(code, int):
        raise BackendError(f"{method}: expected an integer return code, got {code!r}", method=method)
    if code < 0:
        raise BackendError(f"{method} returned {code_text(code, method)}", code=code, method=method)
    if code > 0:
        raise CommandNotExecuted(method, code)
    return code


@dataclass(frozen=True)
class JointMap:
    """Paper convention <-> controller convention, per joint: q_ctrl = sign * q_paper + offset [rad]."""

    offset: tuple[float, ...] = (0.0,) * 6
    sign: tuple[float, ...] = (1.0,) * 6

    def __post_init__(self) -> None:
        if len(self.offset) != 6 or len(self.sign) != 6 or any(s not in (1.0, -1.0) for s in self.sign):
            raise ValueError("JointMap needs 6 offsets and 6 signs of +-1")

    def to_ctrl(self, q) -> np.ndarray:
        return np.asarray(self.sign) * np.asarray(q, float) + np.asarray(self.offset)

    def to_paper(self, q) -> np.ndarray:
        return (np.asarray(q, float) - np.asarray(self.offset)) * np.asarray(self.sign)

    def limits_to_paper(self, qmin, qmax) -> tuple[np.ndarray, np.ndarray]:
        a, b = self.to_paper(qmin), self.to_paper(qmax)
        return np.minimum(a, b), np.maximum(a, b)


@dataclass(frozen=True)
class RobotSnapshot:
    """One read of the controller: joints (paper convention) [rad], modes as the controller's strings."""

    q: np.ndarray
    robot_mode: str
    safety_mode: str
    exec_id: int
    steady: bool
    collision: bool
    stamp: float = field(default_factory=time.monotonic)

    @property
    def motion_allowed(self) -> bool:
        """Running with safety Normal or ReducedMode, and no collision flag."""
        return (self.robot_mode == MOTION_ROBOT_MODE and self.safety_mode in MOTION_SAFETY_MODES
                and not self.collision)


@dataclass(frozen=True)
class Limits:
    """Joint limits in force, paper convention: positions [rad], speeds [rad/s], accelerations [rad/s^2]."""

    q_min: np.ndarray
    q_max: np.ndarray
    v_max: np.ndarray
    a_max: np.ndarray


class AuboBackend(abc.ABC):
    """What the driver front needs from an AUBO controller. Calls block; failures raise BackendError."""

    name = "abstract"

    def __init__(self, joint_map: JointMap | None = None) -> None:
        self.joint_map = joint_map or JointMap()

    @property
    @abc.abstractmethod
    def connected(self) -> bool:
        """True while the link is up."""

    @abc.abstractmethod
    def connect(self) -> None:
        """Open the link, check the interface version, log in."""

    @abc.abstractmethod
    def close(self) -> None:
        """Close the link (idempotent)."""

    @abc.abstractmethod
    def startup(self, timeout_s: float) -> None:
        """Power on and release the brakes; return once the robot mode is Running (BackendError on timeout)."""

    @abc.abstractmethod
    def read_state(self) -> RobotSnapshot:
        """Joints, modes, execution id, steadiness and collision flag."""

    @abc.abstractmethod
    def limits(self) -> Limits:
        """Joint limits in force (RobotConfig.getLimit*), paper convention."""

    @abc.abstractmethod
    def move_joint(self, q, a: float, v: float, duration: float) -> None:
        """Queue one joint move to q (paper convention) [rad] with a [rad/s^2], v [rad/s], duration [s]."""

    def move_joints(self, points) -> None:
        """Queue joint moves in order, points of (q, a, v, duration); the first one refused raises (the caller
        then stops, which drops what was queued). A backend may send them in one exchange."""
        for q, a, v, duration in points:
            self.move_joint(q, a, v, duration)

    @abc.abstractmethod
    def stop(self, acc: float) -> None:
        """Brake at acc [rad/s^2] and drop every queued motion."""

    @abc.abstractmethod
    def set_speed_fraction(self, fraction: float) -> None:
        """Scale every motion's speed by fraction in (0, 1]."""

    @abc.abstractmethod
    def unlock_protective_stop(self) -> None:
        """Clear a protective (or collision) stop."""

    @property
    def stats(self) -> dict:
        """Link statistics for /diagnostics (calls, timeouts, round-trip figures)."""
        return {}
