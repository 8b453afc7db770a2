"""What the AUBO carries, as links: the gripper and the held tube or rack, spherocylinders fixed to the flange.

Geometry (the same one cell/joints.py and vision/toolpoint.py use to place the tube): the gripper runs from
the flange centre P along the flange normal n to the held tube's axis at C = P + gripper_length·n. The tube's
axis u is the upward vertical made normal to n (exactly vertical when n is horizontal, Eq. 17); its mouth is
grip_below_mouth above C and its bottom tube_length below the mouth. A rack hangs below the gripper
(n down, Eq. 16): a horizontal capsule through C + rack_radius·n along the flange's x axis. Pure numpy.
"""
from __future__ import annotations

import numpy as np

from aliquot_planner.config import AuboGeometry
from aliquot_planner.kinematics import aubo as ak

#: Payload links by what the AUBO carries (None and "none": the gripper alone).
PAYLOAD_LINKS = {"none": ("gripper",), "tube": ("gripper", "tube"), "rack": ("gripper", "rack")}
CARRYING = ("none", "tube", "rack")


def _key(carrying: str | None) -> str:
    key = "none" if carrying is None else carrying
    if key not in PAYLOAD_LINKS:
        raise ValueError(f"carrying must be None, 'none', 'tube' or 'rack', got {carrying!r}")
    return key


def link_names(carrying: str | None) -> tuple[str, ...]:
    """Names of the payload links for what the AUBO carries."""
    return PAYLOAD_LINKS[_key(carrying)]


def _tube_axis(n: np.ndarray) -> np.ndarray:
    """Unit axis u (..., 3) of the held tube (mouth up): world z made normal to the flange normal n."""
    z = np.array([0.0, 0.0, 1.0])
    u = z - (n @ z)[..., None] * n
    norm = np.linalg.norm(u, axis=-1, keepdims=True)
    # n vertical (a rack grip): no tube axis; take the flange x axis so the formula stays finite
    return np.where(norm > 1e-9, u / np.maximum(norm, 1e-12), np.array([1.0, 0.0, 0.0]))


def payload_segments(q: np.ndarray, g: AuboGeometry, base: np.ndarray | None = None,
                     carrying: str | None = None) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """Payload link axes (..., k, 2, 3) [m], radii (k,) [m] and names for joints q (..., 6) [rad]."""
    key = _key(carrying)
    pg = g.payload
    P, R = ak.flange_frame(q, g, base)
    n, x = R[..., :, 2], R[..., :, 0]
    C = P + pg.gripper_length_m * n
    segs = [np.stack([P, C], axis=-2)]
    radii = [pg.gripper_radius_m]
    if key == "tube":
        u = _tube_axis(n)
        mouth = C + pg.grip_below_mouth_m * u
        segs.append(np.stack([mouth, mouth - pg.tube_length_m * u], axis=-2))
        radii.append(pg.tube_radius_m)
    elif key == "rack":
        mid = C + pg.rack_radius_m * n
        half = 0.5 * pg.rack_length_m * x
        segs.append(np.stack([mid - half, mid + half], axis=-2))
        radii.append(pg.rack_radius_m)
    return np.stack(segs, axis=-3), np.array(radii), PAYLOAD_LINKS[key]


def tube_mouth_axis(q: np.ndarray, g: AuboGeometry, base: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The held tube's mouth (..., 3) [m] and its unit axis u (..., 3), pointing out of the mouth."""
    P, R = ak.flange_frame(q, g, base)
    n = R[..., :, 2]
    u = _tube_axis(n)
    return P + g.payload.gripper_length_m * n + g.payload.grip_below_mouth_m * u, u


def all_segments(q: np.ndarray, g: AuboGeometry, base: np.ndarray | None = None,
                 carrying: str | None = None) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """The arm's 8 links followed by the payload's: axes (..., 8 + k, 2, 3), radii and names."""
    seg, r = ak.link_segments(q, g, base)
    ps, pr, pn = payload_segments(q, g, base, carrying)
    return np.concatenate([seg, ps], axis=-3), np.concatenate([r, pr]), ak.LINK_NAMES + pn
