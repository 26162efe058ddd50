"""Rigid objects and simple mechanisms generated from parameters: blocks, cylinders, markers, buttons."""

from __future__ import annotations

from .urdf import Joint, Link, Rgba, Shape, urdf_text


def block_urdf(size: tuple[float, float, float], rgba: Rgba, mass: float = 0.1) -> str:
    return urdf_text("block", [Link("base", [Shape("box", tuple(size), rgba=rgba)], mass)])


def cylinder_urdf(radius: float, height: float, rgba: Rgba, mass: float = 0.1) -> str:
    return urdf_text("cylinder", [Link("base", [Shape("cylinder", (radius, height), rgba=rgba)], mass)])


def marker_urdf(radius: float, rgba: Rgba) -> str:
    """A visual-only sphere (no collision), e.g. the height a lifted block must reach."""
    return urdf_text("marker", [Link("base", [Shape("sphere", (radius,), rgba=rgba, collide=False)], 0.0)])


def flat_target_urdf(size: tuple[float, float], rgba: Rgba) -> str:
    """A thin square on the table that objects can slide over."""
    return urdf_text("target", [Link("base", [Shape("box", (size[0], size[1], 0.002), rgba=rgba)], 0.0)])


BUTTON_TRAVEL = 0.012


CAP_RGBA: Rgba = (0.85, 0.1, 0.1, 1.0)  # RLBench's button top is red whatever the variation's colour


def button_urdf(base_rgba: Rgba, base_size: float = 0.07, cap_radius: float = 0.022) -> str:
    """A push button as RLBench's: a square base of the variation's colour (link `base`) and a red round cap
    (link `cap`) on a prismatic joint that travels BUTTON_TRAVEL down; joint friction keeps it where it was
    pushed."""
    base = Link("base", [Shape("box", (base_size, base_size, 0.03), xyz=(0, 0, 0.015), rgba=base_rgba)], 0.5)
    cap = Link("cap", [Shape("cylinder", (cap_radius, 0.02), xyz=(0, 0, 0.0), rgba=CAP_RGBA)], 0.02)
    joint = Joint("press", "prismatic", "base", "cap", xyz=(0, 0, 0.035), axis=(0, 0, 1), lower=-BUTTON_TRAVEL, upper=0.0)
    return urdf_text("button", [base, cap], [joint])
