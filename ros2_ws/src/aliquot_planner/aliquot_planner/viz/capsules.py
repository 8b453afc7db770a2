"""Spherocylinders as the primitives RViz and Foxglove draw: a cylinder along the axis and a sphere at each
end. Pure numpy: poses (centre [m], orientation quaternion x, y, z, w) and sizes [m]; the robot markers node
only copies them into visualization_msgs/Marker.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def quat_z_to(d: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4) as (x, y, z, w) turning +z onto the directions d (..., 3) (any length > 0;
    a zero direction gives the identity). The shortest turn: axis z × d, angle arccos(z·d/|d|)."""
    d = np.asarray(d, dtype=float)
    n = np.linalg.norm(d, axis=-1, keepdims=True)
    u = np.where(n > 1e-12, d / np.maximum(n, 1e-300), np.array([0.0, 0.0, 1.0]))
    q = np.stack([-u[..., 1], u[..., 0], np.zeros_like(u[..., 0]), 1.0 + u[..., 2]], axis=-1)
    qn = np.linalg.norm(q, axis=-1, keepdims=True)
    # d = -z: any axis normal to z; turn half a revolution about x
    flip = qn[..., 0] < 1e-9
    q = np.where(flip[..., None], np.array([1.0, 0.0, 0.0, 0.0]), q / np.maximum(qn, 1e-300))
    return q


def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """v (..., 3) turned by unit quaternions q (..., 4) (x, y, z, w)."""
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    xyz, w = q[..., :3], q[..., 3:4]
    t = 2.0 * np.cross(xyz, v)
    return v + w * t + np.cross(xyz, t)


@dataclass(frozen=True)
class Capsules:
    """Cylinders (centre (k, 3), quaternion (k, 4), length (k,), diameter (k,)) and end spheres
    (centres (k, 2, 3), diameter (k,)) of k spherocylinders [m]."""

    centre: np.ndarray
    quat: np.ndarray
    length: np.ndarray
    diameter: np.ndarray
    ends: np.ndarray


def capsules(axes: np.ndarray, radii: np.ndarray) -> Capsules:
    """The primitives of spherocylinders with axes (k, 2, 3) [m] and radii (k,) [m]."""
    axes = np.asarray(axes, dtype=float).reshape(-1, 2, 3)
    radii = np.asarray(radii, dtype=float).reshape(-1)
    if len(radii) != len(axes):
        raise ValueError(f"{len(axes)} axes but {len(radii)} radii")
    if not (np.all(np.isfinite(axes)) and np.all(np.isfinite(radii)) and np.all(radii >= 0)):
        raise ValueError("axes and radii must be finite, radii >= 0")
    d = axes[:, 1] - axes[:, 0]
    return Capsules(centre=0.5 * (axes[:, 0] + axes[:, 1]), quat=quat_z_to(d), length=np.linalg.norm(d, axis=-1),
                    diameter=2.0 * radii, ends=axes.copy())
