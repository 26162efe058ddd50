"""New articulated categories (L3): a toilet whose lid lifts on a hinge at the back, and a barbecue grill
whose hood closes on a hinge at the back. Both follow the appliance conventions of `appliances`: front
towards -x, origin in the middle of the footprint on the table, the moving part's joint `hinge` opening
by positive angles from 0 (shut) and lying on its lower limit when shut."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .appliances import LEVEL_CYLINDER, Appliance, Handle, HingedPanel, handle_link
from .urdf import Joint, Link, Rgba, Shape, urdf_text

PEDESTAL_HEIGHT = 0.06  # the toilet's bowl stands on a narrower foot this high


# --------------------------------------------------------------------------- toilet


@dataclass(frozen=True)
class ToiletParams:
    """A bowl on a pedestal, a cistern at the back and a lid (link `seat`) hinged in front of the cistern,
    with a tab at its front that overhangs the bowl: what a hand lifts it by. Sizes in metres."""

    name: str = "toilet"
    seat_height: float = 0.15  # top of the bowl's rim
    bowl_radius: float = 0.09
    bowl_to_hinge: float = 0.17  # from the bowl's centre back to the hinge
    lid_thickness: float = 0.014
    tab: tuple[float, float] = (0.03, 0.05)  # overhang beyond the lid's front, width
    cistern: tuple[float, float, float] = (0.08, 0.22, 0.17)  # depth, width, height above the rim
    open_limit: float = np.radians(100.0)  # the lid rests against the cistern
    porcelain_rgba: Rgba = (0.96, 0.96, 0.95, 1.0)
    lid_rgba: Rgba = (0.86, 0.88, 0.92, 1.0)
    water_rgba: Rgba = (0.55, 0.7, 0.8, 1.0)
    body_mass: float = 8.0
    lid_mass: float = 0.4


TOILET = ToiletParams()


def toilet(p: ToiletParams) -> Appliance:
    h, r, t = p.seat_height, p.bowl_radius, p.lid_thickness
    cistern_depth, cistern_width, cistern_height = p.cistern
    tab_length, tab_width = p.tab
    # The hinge sits far enough in front of the cistern that the lid, turned to its limit, leans on the
    # cistern's top edge.
    lean = np.pi - p.open_limit
    hinge_gap = cistern_height / np.tan(lean) + t / np.sin(lean)
    depth = r + p.bowl_to_hinge + hinge_gap + cistern_depth
    bowl_x = -depth / 2 + r
    hinge_x = bowl_x + p.bowl_to_hinge
    cistern_x = depth / 2 - cistern_depth / 2
    rear_length = cistern_x - bowl_x  # the bowl's back half, under the hinge, up to the cistern
    foot, bowl_z = PEDESTAL_HEIGHT, (h + PEDESTAL_HEIGHT) / 2
    body = [
        Shape("cylinder", (r, h - foot), xyz=(bowl_x, 0, bowl_z), rgba=p.porcelain_rgba),
        Shape("box", (rear_length, 1.6 * r, h - foot), xyz=(bowl_x + rear_length / 2, 0, bowl_z), rgba=p.porcelain_rgba),
        Shape("box", (1.4 * r + p.bowl_to_hinge / 2, 1.1 * r, foot), xyz=(bowl_x + p.bowl_to_hinge / 4, 0, foot / 2),
              rgba=p.porcelain_rgba),
        Shape("box", (cistern_depth, cistern_width, h + cistern_height), xyz=(cistern_x, 0, (h + cistern_height) / 2),
              rgba=p.porcelain_rgba),
        Shape("box", (cistern_depth + 0.01, cistern_width + 0.01, 0.012),
              xyz=(cistern_x, 0, h + cistern_height + 0.006), rgba=p.porcelain_rgba),  # cistern lid
        Shape("cylinder", (0.015, 0.004), xyz=(cistern_x, 0, h + cistern_height + 0.014), rgba=(0.75, 0.75, 0.78, 1.0),
              collide=False),  # flush button
        Shape("cylinder", (r * 0.75, 0.002), xyz=(bowl_x, 0, h - 0.001), rgba=p.water_rgba, collide=False),
    ]
    # lid: link frame on the hinge line, shut it lies on the rim with its outer face up
    disc = r + 0.005
    reach = p.bowl_to_hinge + disc  # hinge to the lid's front, before the tab
    lid = [
        Shape("cylinder", (disc, t), xyz=(-(reach - disc), 0, t / 2), rgba=p.lid_rgba),
        Shape("box", (reach - disc, 1.6 * disc, t), xyz=(-(reach - disc) / 2, 0, t / 2), rgba=p.lid_rgba),
        Shape("box", (tab_length + 0.01, tab_width, t), xyz=(-(reach + tab_length / 2 - 0.005), 0, t / 2),
              rgba=p.lid_rgba),
        *[Shape("cylinder", (0.008, 0.03), xyz=(0, y, 0.004), rpy=LEVEL_CYLINDER, rgba=(0.75, 0.75, 0.78, 1.0),
                collide=False) for y in (-0.06, 0.06)],  # hinge barrels
    ]
    joints = [Joint("hinge", "revolute", "base", "seat", xyz=(hinge_x, 0, h), axis=(0, 1, 0), lower=0.0,
                    upper=p.open_limit)]
    links = [Link("base", body, p.body_mass), Link("seat", lid, p.lid_mass)]
    panel = HingedPanel("seat", axis=(0, 1, 0), span=(-1, 0, 0), outward=(0, 0, 1), hinge_line=(0, 1, 0),
                        centre=(0, 0, 0), length=reach + tab_length, width=2 * disc, thickness=t,
                        open_limit=p.open_limit)
    size = (depth + tab_length, max(cistern_width, 2 * disc), h + cistern_height + 0.016)
    return Appliance(p.name, urdf_text(p.name, links, joints), panel, size, grip=None)


# --------------------------------------------------------------------------- barbecue grill


@dataclass(frozen=True)
class GrillParams:
    """A firebox on four legs with a hood (link `lid`) hinged along its back top edge and a level bar
    handle on the hood's front. Sizes in metres."""

    name: str = "grill"
    firebox: tuple[float, float, float] = (0.22, 0.34, 0.10)  # depth, width, height
    leg_height: float = 0.09
    hood_height: float = 0.07
    wall: float = 0.01
    handle: Handle = field(default_factory=lambda: Handle("bar", level=True, length=0.16, thickness=0.016,
                                                          standoff=0.035, rgba=(0.48, 0.31, 0.18, 1.0)))
    body_rgba: Rgba = (0.13, 0.13, 0.14, 1.0)
    hood_rgba: Rgba = (0.16, 0.16, 0.18, 1.0)
    grate_rgba: Rgba = (0.6, 0.6, 0.62, 1.0)
    open_limit: float = np.radians(100.0)
    body_mass: float = 6.0
    hood_mass: float = 0.8


GRILL = GrillParams()


def grill(p: GrillParams) -> Appliance:
    depth, width, height = p.firebox
    w, legs, hh = p.wall, p.leg_height, p.hood_height
    rim = legs + height
    mid = legs + height / 2
    body = [
        Shape("box", (depth, width, w), xyz=(0, 0, legs + w / 2), rgba=p.body_rgba),
        *[Shape("box", (w, width, height), xyz=(sx * (depth - w) / 2, 0, mid), rgba=p.body_rgba) for sx in (-1, 1)],
        *[Shape("box", (depth, w, height), xyz=(0, sy * (width - w) / 2, mid), rgba=p.body_rgba) for sy in (-1, 1)],
        *[Shape("cylinder", (0.012, legs), xyz=(sx * (depth / 2 - 0.02), sy * (width / 2 - 0.02), legs / 2),
                rgba=p.body_rgba) for sx in (-1, 1) for sy in (-1, 1)],
        # the grate: bars across the firebox, seen when the hood is up
        *[Shape("box", (depth - 2 * w, 0.006, 0.006), xyz=(0, y, rim - 0.02), rgba=p.grate_rgba, collide=False)
          for y in np.linspace(-(width / 2 - 0.03), width / 2 - 0.03, 9)],
        Shape("box", (depth - 2 * w, width - 2 * w, 0.002), xyz=(0, 0, legs + w + 0.001), rgba=(0.25, 0.08, 0.03, 1.0),
              collide=False),  # embers
    ]
    # hood: link frame on the hinge line at the firebox's back top edge; shut it rests on the rim
    wall_height = hh - w
    hood = [
        Shape("box", (depth, width, w), xyz=(-depth / 2, 0, hh - w / 2), rgba=p.hood_rgba),
        *[Shape("box", (w, width, wall_height), xyz=(x, 0, wall_height / 2), rgba=p.hood_rgba)
          for x in (-depth + w / 2, -w / 2)],
        *[Shape("box", (depth - 2 * w, w, wall_height), xyz=(-depth / 2, y, wall_height / 2), rgba=p.hood_rgba)
          for y in (-(width - w) / 2, (width - w) / 2)],
    ]
    handle = p.handle
    joints = [
        Joint("hinge", "revolute", "base", "lid", xyz=(depth / 2, 0, rim), axis=(0, 1, 0), lower=0.0,
              upper=p.open_limit),
        Joint("handle_mount", "fixed", "lid", "handle",
              xyz=(-depth - handle.standoff - handle.thickness / 2, 0, hh * 0.55)),
    ]
    links = [Link("base", body, p.body_mass), Link("lid", hood, p.hood_mass), handle_link(handle)]
    panel = HingedPanel("lid", axis=(0, 1, 0), span=(-1, 0, 0), outward=(0, 0, 1), hinge_line=(0, 1, 0),
                        centre=(0, 0, 0), length=depth, width=width, thickness=hh, open_limit=p.open_limit)
    size = (depth + handle.standoff + handle.thickness, width, rim + hh)
    return Appliance(p.name, urdf_text(p.name, links, joints), panel, size, handle.grip())
