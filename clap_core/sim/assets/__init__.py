"""Procedural assets: URDF text generated from parameters (urdf), rigid objects (objects), articulated objects (articulated)."""

from .urdf import Joint, Link, Shape, box_urdf, link_index, load_urdf, urdf_text, write_cached

__all__ = ["Joint", "Link", "Shape", "box_urdf", "link_index", "load_urdf", "urdf_text", "write_cached"]
