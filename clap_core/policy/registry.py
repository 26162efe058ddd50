"""Policies by name, for the command line."""

from __future__ import annotations

from ..errors import ClapError
from .base import Policy
from .expert import ExpertPolicy

POLICIES = {"expert": ExpertPolicy}


def make_policy(name: str) -> Policy:
    if name not in POLICIES:
        raise ClapError(f"unknown policy {name!r}; available: {', '.join(POLICIES)}")
    return POLICIES[name]()
