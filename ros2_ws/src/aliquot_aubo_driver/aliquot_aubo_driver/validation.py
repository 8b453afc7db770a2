"""The AUBO's joints for the framework's trajectory validation (aliquot_planner.guarded.validation: the
checks, the stamp policy and the meaning of each limit are there, the same for every driver)."""
from __future__ import annotations

from aliquot_planner.guarded.validation import (
    CommandRejected,
    Limits,
    Motion,
    TrajectoryCommand,
    validate,
)
from aliquot_planner.kinematics.aubo import JOINT_NAMES

__all__ = ["JOINT_NAMES", "CommandRejected", "Limits", "Motion", "TrajectoryCommand", "validate_trajectory"]


def validate_trajectory(cmd: TrajectoryCommand, q_now, now_s: float, lim: Limits) -> Motion:
    """validate() with the AUBO's joint names (paper convention)."""
    return validate(cmd, q_now, JOINT_NAMES, lim, now_s)
