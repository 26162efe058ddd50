"""URDF text written by the project: shapes, links and joints, and loading into a world.

Objects are generated from parameters (size, colour, shape) rather than shipped as files, so a new
instance is one function call. The text is cached on disk by content hash, because PyBullet loads
URDF from files only.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pybullet as pb

if TYPE_CHECKING:
    from ..world import World

Vec3 = tuple[float, float, float]
Rgba = tuple[float, float, float, float]


@dataclass(frozen=True)
class Shape:
    """One geometry of a link. `size`: box full extents (x, y, z); cylinder (radius, length); sphere (radius,);
    mesh (scale x, y, z) with `mesh` the path of an OBJ file."""

    kind: str
    size: tuple[float, ...]
    xyz: Vec3 = (0.0, 0.0, 0.0)
    rpy: Vec3 = (0.0, 0.0, 0.0)
    rgba: Rgba | None = None
    collide: bool = True
    visual: bool = True
    mesh: str | None = None

    def half_extents(self) -> np.ndarray:
        if self.kind == "box":
            return np.asarray(self.size) / 2
        if self.kind == "cylinder":
            r, h = self.size
            return np.array([r, r, h / 2])
        if self.kind == "sphere":
            return np.full(3, self.size[0])
        return np.asarray(self.size) * 0.05  # meshes: unit-scale outlines about 10 cm across

    def geometry_xml(self) -> str:
        if self.kind == "box":
            return '<box size="{:.5f} {:.5f} {:.5f}"/>'.format(*self.size)
        if self.kind == "cylinder":
            return '<cylinder radius="{:.5f}" length="{:.5f}"/>'.format(*self.size)
        if self.kind == "sphere":
            return '<sphere radius="{:.5f}"/>'.format(self.size[0])
        if self.kind == "mesh":
            return '<mesh filename="{}" scale="{:.5f} {:.5f} {:.5f}"/>'.format(self.mesh, *self.size)
        raise ValueError(f"unknown shape kind {self.kind!r}")


@dataclass
class Link:
    name: str
    shapes: list[Shape] = field(default_factory=list)
    mass: float = 0.1


@dataclass(frozen=True)
class Joint:
    name: str
    kind: str  # fixed | revolute | prismatic
    parent: str
    child: str
    xyz: Vec3 = (0.0, 0.0, 0.0)
    rpy: Vec3 = (0.0, 0.0, 0.0)
    axis: Vec3 = (0.0, 0.0, 1.0)
    lower: float = 0.0
    upper: float = 0.0


def _origin(xyz, rpy) -> str:
    return '<origin xyz="{:.5f} {:.5f} {:.5f}" rpy="{:.5f} {:.5f} {:.5f}"/>'.format(*xyz, *rpy)


def _link_xml(link: Link) -> str:
    parts = [f'<link name="{link.name}">']
    if link.shapes:
        lo = np.min([np.asarray(s.xyz) - s.half_extents() for s in link.shapes], axis=0)
        hi = np.max([np.asarray(s.xyz) + s.half_extents() for s in link.shapes], axis=0)
        centre, ext = (lo + hi) / 2, np.maximum(hi - lo, 1e-3)
    else:
        centre, ext = np.zeros(3), np.full(3, 0.01)
    m = max(link.mass, 1e-4)
    ixx, iyy, izz = (m / 12 * (ext[1] ** 2 + ext[2] ** 2), m / 12 * (ext[0] ** 2 + ext[2] ** 2),
                     m / 12 * (ext[0] ** 2 + ext[1] ** 2))
    parts.append(
        f'<inertial>{_origin(centre, (0, 0, 0))}<mass value="{m:.5f}"/>'
        f'<inertia ixx="{ixx:.3e}" ixy="0" ixz="0" iyy="{iyy:.3e}" iyz="0" izz="{izz:.3e}"/></inertial>'
    )
    for i, s in enumerate(link.shapes):
        if s.visual:
            rgba = s.rgba or (0.7, 0.7, 0.7, 1.0)
            parts.append(
                f"<visual>{_origin(s.xyz, s.rpy)}<geometry>{s.geometry_xml()}</geometry>"
                f'<material name="{link.name}_m{i}"><color rgba="{rgba[0]:.4f} {rgba[1]:.4f} {rgba[2]:.4f} {rgba[3]:.4f}"/>'
                f"</material></visual>"
            )
        if s.collide:
            parts.append(f"<collision>{_origin(s.xyz, s.rpy)}<geometry>{s.geometry_xml()}</geometry></collision>")
    parts.append("</link>")
    return "\n".join(parts)


def _joint_xml(j: Joint) -> str:
    limit = ""
    if j.kind in ("revolute", "prismatic"):
        limit = f'<limit lower="{j.lower:.5f}" upper="{j.upper:.5f}" effort="100" velocity="5"/>'
    axis = '<axis xyz="{:.4f} {:.4f} {:.4f}"/>'.format(*j.axis) if j.kind != "fixed" else ""
    return (
        f'<joint name="{j.name}" type="{j.kind}"><parent link="{j.parent}"/><child link="{j.child}"/>'
        f"{_origin(j.xyz, j.rpy)}{axis}{limit}</joint>"
    )


def urdf_text(name: str, links: list[Link], joints: list[Joint] = ()) -> str:
    """A complete URDF document; the first link is the base. One element a line: PyBullet's reader rejected some
    documents written as one long line (a tag name or an attribute cut in two) that load line by line."""
    body = "\n".join([*(_link_xml(link) for link in links), *(_joint_xml(j) for j in joints)])
    return f'<?xml version="1.0"?><robot name="{name}">{body}</robot>'


def box_urdf(name: str, size: Vec3, rgba, mass: float = 0.1) -> str:
    return urdf_text(name, [Link("base", [Shape("box", tuple(size), rgba=tuple(rgba))], mass)])


def asset_cache_dir() -> Path:
    path = Path(os.environ.get("CLAP_ASSET_CACHE", Path(tempfile.gettempdir()) / f"clap-assets-{os.getuid()}"))
    path.mkdir(parents=True, exist_ok=True)
    return path


def write_cached(text: str, suffix: str) -> Path:
    """Write generated asset text once per content; atomic so that parallel workers never read half a file."""
    path = asset_cache_dir() / (hashlib.sha1(text.encode()).hexdigest()[:16] + suffix)
    if not path.exists():
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(text)
        os.replace(tmp, path)
    return path


def load_urdf(
    world: "World",
    text: str,
    position: Vec3,
    orientation=(0.0, 0.0, 0.0, 1.0),
    fixed: bool = False,
    joint_friction: float = 0.5,
    joint_damping: float = 0.5,
    self_collision: bool = False,
) -> int:
    """Load generated URDF. Articulated joints get their default motor replaced by a little friction and
    damping, so that doors and drawers move only when pushed. `self_collision` lets links of the body that
    are not parent and child collide (a latch against its frame); PyBullet ignores them by default."""
    path = write_cached(text, ".urdf")
    flags = pb.URDF_USE_INERTIA_FROM_FILE
    if self_collision:
        flags |= pb.URDF_USE_SELF_COLLISION | pb.URDF_USE_SELF_COLLISION_EXCLUDE_PARENT
    body = pb.loadURDF(
        str(path), position, orientation, useFixedBase=fixed, physicsClientId=world.client,
        flags=flags,
    )
    for j in range(pb.getNumJoints(body, physicsClientId=world.client)):
        if pb.getJointInfo(body, j, physicsClientId=world.client)[2] == pb.JOINT_FIXED:
            continue
        pb.setJointMotorControl2(body, j, pb.VELOCITY_CONTROL, targetVelocity=0, force=joint_friction,
                                 physicsClientId=world.client)
        pb.changeDynamics(body, j, jointDamping=joint_damping, physicsClientId=world.client)
    return body


def link_index(world: "World", body: int, link_name: str) -> int:
    """Index of a link by name (-1 for the base link)."""
    c = world.client
    if pb.getBodyInfo(body, physicsClientId=c)[0].decode() == link_name:
        return -1
    for j in range(pb.getNumJoints(body, physicsClientId=c)):
        if pb.getJointInfo(body, j, physicsClientId=c)[12].decode() == link_name:
            return j
    raise KeyError(f"body {body} has no link {link_name!r}")
