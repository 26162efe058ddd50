"""Rigid objects of shapes the training scenes never show: a cylinder, a star, a crescent moon and a rubber duck
(and a block, so that put_items_in_drawer takes all its items alike).

The star and the moon are flat outlines extruded into OBJ meshes written by the project. PyBullet collides
with a mesh through the convex hull of each object in the file, which would fill the star's notches and
the moon's hollow, so their collision mesh is an exact convex partition of the outline, one extruded
piece per OBJ object. (pybullet.vhacd was tried first: it stops after two clipping levels, four hulls,
whatever its depth and concavity settings, which fills a sixth of the moon's hollow and a tenth of the
star's notches, and it takes 5-10 s per shape.)
Every body's frame is its centre of mass, where the URDF writer puts it: the area centroid of an outline,
the centre of the bounding box of a compound, so that `World.pose` is the body frame and the grasp
points below are offsets in it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache
from itertools import combinations

import numpy as np

from .objects import block_urdf, cylinder_urdf
from .urdf import Link, Rgba, Shape, urdf_text, write_cached

DARK: Rgba = (0.05, 0.05, 0.05, 1.0)


@dataclass(frozen=True)
class GraspableObject:
    """A generated object and how to take it from above: the grasp point in the body frame, the
    direction the fingers close along (angle in the body's xy plane) and the width of the part they
    close on, which must be well under the gripper's 8 cm opening."""

    urdf: str
    rest_height: float  # body frame above the table when the object lies in its resting pose
    grasp_point: tuple[float, float, float]
    closing_angle: float
    grasp_width: float
    footprint: float  # radius around the body frame that the object covers on the table, whatever its yaw


# ----------------------------------------------------------------------- outlines and meshes
def cross2d(a, b) -> np.ndarray:
    """z component of the cross product of planar vectors (..., 2): positive when b turns left of a."""
    a, b = np.asarray(a), np.asarray(b)
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def polygon_area_centroid(outline: np.ndarray) -> tuple[float, np.ndarray]:
    """Signed area (positive counter-clockwise) and centroid of a simple polygon (N, 2)."""
    x, y = outline.T
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    area = cross.sum() / 2
    centroid = np.array([((x + xn) * cross).sum(), ((y + yn) * cross).sum()]) / (6 * area)
    return float(area), centroid


def triangulate(outline: np.ndarray) -> list[tuple[int, int, int]]:
    """Ear-clipping triangulation of a simple counter-clockwise polygon (N, 2), concave ones included."""
    remaining = list(range(len(outline)))
    triangles = []
    while len(remaining) > 3:
        n = len(remaining)
        for k in range(n):
            i, j, l = remaining[k - 1], remaining[k], remaining[(k + 1) % n]
            a, b, c = outline[i], outline[j], outline[l]
            if cross2d(b - a, c - b) <= 0:
                continue  # reflex (or flat) corner: not an ear
            others = outline[[m for m in remaining if m not in (i, j, l)]]
            # barycentric signs: an ear holds no other vertex of the polygon
            d1, d2, d3 = (cross2d(q - p, others - p) for p, q in ((a, b), (b, c), (c, a)))
            if not np.any((d1 >= 0) & (d2 >= 0) & (d3 >= 0)):
                triangles.append((i, j, l))
                del remaining[k]
                break
        else:
            raise ValueError("outline is not a simple counter-clockwise polygon")
    triangles.append(tuple(remaining))
    return triangles


def convex_parts(outline: np.ndarray) -> list[list[int]]:
    """An exact convex partition of a simple counter-clockwise polygon (N, 2), as lists of vertex indices
    (Hertel-Mehlhorn: triangulate, then merge neighbours wherever the union stays convex)."""
    parts = [list(t) for t in triangulate(outline)]
    merged = True
    while merged:
        merged = False
        for a, b in combinations(range(len(parts)), 2):
            union = _merge_along_shared_edge(parts[a], parts[b])
            if union is not None and _is_convex(outline[union]):
                parts[a] = union
                del parts[b]
                merged = True
                break
    return parts


def _merge_along_shared_edge(p: list[int], q: list[int]) -> list[int] | None:
    """The polygon p + q if they share an edge (i -> j in p, j -> i in q), else None."""
    for k, i in enumerate(p):
        j = p[(k + 1) % len(p)]
        for m, qj in enumerate(q):
            if qj == j and q[(m + 1) % len(q)] == i:
                p_from_j = p[k + 1:] + p[:k + 1]  # j ... i
                q_from_i = q[m + 1:] + q[:m + 1]  # i ... j
                return p_from_j + q_from_i[1:-1]
    return None


def _is_convex(polygon: np.ndarray) -> bool:
    edges = np.roll(polygon, -1, axis=0) - polygon
    return bool(np.all(cross2d(edges, np.roll(edges, -1, axis=0)) >= -1e-12))


def extrusion_obj(polygons: list[np.ndarray], thickness: float) -> str:
    """OBJ text of counter-clockwise polygons (each (N, 2)) extruded along z about z = 0, one OBJ object
    each (PyBullet collides with each object of a mesh file through its convex hull), with flat normals:
    caps up and down, each side face outwards."""
    lines = ["vn 0 0 -1", "vn 0 0 1"]  # normals 1 and 2: the caps
    faces = []
    vertex_base, normal_base = 0, 2
    half = thickness / 2
    for index, xy in enumerate(polygons):
        n = len(xy)
        lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for z in (-half, half) for x, y in xy]
        edges = np.roll(xy, -1, axis=0) - xy
        outward = np.column_stack([edges[:, 1], -edges[:, 0]]) / np.linalg.norm(edges, axis=1, keepdims=True)
        lines += [f"vn {x:.6f} {y:.6f} 0" for x, y in outward]
        # OBJ indices count from 1; vertex i of the bottom cap is b + i, of the top cap b + n + i
        b = vertex_base + 1
        faces.append(f"o part{index}")
        for i, j, k in triangulate(xy):
            faces.append(f"f {b + i}//1 {b + k}//1 {b + j}//1")
            faces.append(f"f {b + n + i}//2 {b + n + j}//2 {b + n + k}//2")
        for i in range(n):
            j, side = (i + 1) % n, normal_base + 1 + i
            faces.append(f"f {b + i}//{side} {b + j}//{side} {b + n + j}//{side}")
            faces.append(f"f {b + i}//{side} {b + n + j}//{side} {b + n + i}//{side}")
        vertex_base += 2 * n
        normal_base += n
    return "\n".join(lines + faces) + "\n"


def star_outline(points: int = 5, outer_radius: float = 0.035, inner_radius: float = 0.016) -> np.ndarray:
    """A star with one tip along +y, counter-clockwise."""
    angles = np.pi / 2 + np.arange(2 * points) * np.pi / points
    radii = np.where(np.arange(2 * points) % 2 == 0, outer_radius, inner_radius)
    return np.column_stack([radii * np.cos(angles), radii * np.sin(angles)])


@dataclass(frozen=True)
class CrescentGeometry:
    """A disc with an offset disc cut out of it: the horns point along +x, the thick middle is at -x."""

    radius: float = 0.04
    cut_radius: float = 0.033
    cut_offset: float = 0.02  # cut disc's centre along +x

    def horn(self) -> np.ndarray:
        """The upper horn tip (where the two circles cross)."""
        x = (self.radius ** 2 - self.cut_radius ** 2 + self.cut_offset ** 2) / (2 * self.cut_offset)
        return np.array([x, np.sqrt(self.radius ** 2 - x ** 2)])

    def outline(self, segments: int = 16) -> np.ndarray:
        """Counter-clockwise: along the outer circle from the upper horn round the back to the lower horn,
        then back along the cut circle. Each segment of the cut circle is one convex piece of the collision
        shape (two of them meet at a reflex corner), so `segments` trades roundness for contact cost."""
        hx, hy = self.horn()
        outer = np.linspace(np.arctan2(hy, hx), 2 * np.pi - np.arctan2(hy, hx), segments + 1)
        cut_horn = np.arctan2(hy, hx - self.cut_offset)
        inner = np.linspace(2 * np.pi - cut_horn, cut_horn, segments + 1)[1:-1]  # through pi, clockwise
        return np.concatenate([
            np.column_stack([self.radius * np.cos(outer), self.radius * np.sin(outer)]),
            np.column_stack([self.cut_offset + self.cut_radius * np.cos(inner), self.cut_radius * np.sin(inner)]),
        ])

    def middle(self) -> tuple[float, float]:
        """Centre and width of the thick middle along x, in the outline's coordinates."""
        back, front = -self.radius, self.cut_offset - self.cut_radius
        return (back + front) / 2, front - back


@lru_cache(maxsize=None)
def _extruded_urdf(name: str, outline_key: tuple, thickness: float, rgba: Rgba, mass: float) -> str:
    outline = np.array(outline_key).reshape(-1, 2)
    outline = outline - polygon_area_centroid(outline)[1]
    visual = write_cached(extrusion_obj([outline], thickness), ".obj")
    collision = write_cached(extrusion_obj([outline[part] for part in convex_parts(outline)], thickness), ".obj")
    return urdf_text(name, [Link("base", [
        Shape("mesh", (1.0, 1.0, 1.0), rgba=rgba, collide=False, mesh=str(visual)),
        Shape("mesh", (1.0, 1.0, 1.0), visual=False, mesh=str(collision)),
    ], mass)])


def extruded_urdf(name: str, outline: np.ndarray, thickness: float, rgba: Rgba, mass: float = 0.08) -> str:
    """A flat object: the outline extruded about its area centroid, seen as one mesh and colliding as the
    union of the convex pieces of the outline, so that its notches stay open."""
    key = tuple(np.round(np.asarray(outline, dtype=np.float64), 6).ravel())
    return _extruded_urdf(name, key, thickness, tuple(rgba), mass)


# ----------------------------------------------------------------------- the objects
def block_object(rgba: Rgba, side: float = 0.045) -> GraspableObject:
    """A cube, taken across two faces at its middle."""
    return GraspableObject(block_urdf((side,) * 3, rgba), side / 2, (0.0, 0.0, 0.0), 0.0, side, side / np.sqrt(2))


def cylinder_object(rgba: Rgba, radius: float = 0.022, height: float = 0.05) -> GraspableObject:
    """An upright cylinder, taken round its middle (any closing direction)."""
    return GraspableObject(cylinder_urdf(radius, height, rgba), height / 2, (0.0, 0.0, 0.0), 0.0, 2 * radius, radius)


def _reach(outline: np.ndarray) -> float:
    """How far the outline reaches from its area centroid, the extruded body's frame."""
    return float(np.max(np.linalg.norm(outline - polygon_area_centroid(outline)[1], axis=1)))


def star_object(rgba: Rgba, thickness: float = 0.03) -> GraspableObject:
    """A five-pointed star lying flat, taken across its centre from the tip along +y to the notch
    opposite, whose two edges centre the star between the fingers."""
    outline = star_outline()
    width = np.ptp(outline[:, 1])  # at most this: the fingers meet the notch's edges a little inside it
    return GraspableObject(extruded_urdf("star", outline, thickness, rgba), thickness / 2, (0.0, 0.0, 0.0),
                           np.pi / 2, float(width), _reach(outline))


def moon_object(rgba: Rgba, thickness: float = 0.03,
                geometry: CrescentGeometry = CrescentGeometry()) -> GraspableObject:
    """A crescent lying flat, taken across its thick middle."""
    outline = geometry.outline()
    _, centroid = polygon_area_centroid(outline)
    middle, width = geometry.middle()
    return GraspableObject(extruded_urdf("moon", outline, thickness, rgba), thickness / 2,
                           (middle - float(centroid[0]), 0.0, 0.0), 0.0, width, _reach(outline))


def centred(shapes: list[Shape]) -> tuple[list[Shape], np.ndarray]:
    """The shapes moved so that the centre of their bounding box (where the URDF writer puts the centre
    of mass) is the origin, and the offset that was subtracted."""
    lo = np.min([np.asarray(s.xyz) - s.half_extents() for s in shapes], axis=0)
    hi = np.max([np.asarray(s.xyz) + s.half_extents() for s in shapes], axis=0)
    centre = (lo + hi) / 2
    return [replace(s, xyz=tuple(float(v) for v in np.asarray(s.xyz) - centre)) for s in shapes], centre


BEAK: Rgba = (1.0, 0.55, 0.0, 1.0)


def duck_object(rgba: Rgba, mass: float = 0.06) -> GraspableObject:
    """A rubber duck facing +x: a round body on a flat bottom, a head over its front with an orange beak, a
    raised tail. Taken across the body behind the head, high enough that the palm passes over the head."""
    body_r, head_r = 0.025, 0.015
    head = (0.018, 0.0, 0.057)
    shapes = [
        Shape("sphere", (body_r,), xyz=(0.0, 0.0, body_r), rgba=rgba),
        Shape("cylinder", (0.018, 0.006), xyz=(0.0, 0.0, 0.003), rgba=rgba),  # flat bottom: it does not roll
        Shape("sphere", (0.011,), xyz=(-0.024, 0.0, 0.036), rgba=rgba),  # tail
        Shape("sphere", (head_r,), xyz=head, rgba=rgba),
        Shape("box", (0.016, 0.014, 0.005), xyz=(head[0] + 0.018, 0.0, head[2] - 0.004), rgba=BEAK),
        *(Shape("sphere", (0.0028,), xyz=(head[0] + 0.011, y, head[2] + 0.006), rgba=DARK, collide=False)
          for y in (-0.0085, 0.0085)),  # painted eyes
    ]
    shapes, centre = centred(shapes)
    grasp_z = body_r + 0.006
    grasp = np.array([-0.008, 0.0, grasp_z]) - centre
    width = 2 * np.sqrt(body_r ** 2 - (grasp_z - body_r) ** 2)
    lo = np.min([np.asarray(s.xyz) - s.half_extents() for s in shapes], axis=0)
    return GraspableObject(urdf_text("duck", [Link("base", shapes, mass)]), float(centre[2]),
                           tuple(float(v) for v in grasp), np.pi / 2, float(width), float(np.hypot(*lo[:2])))
