"""Policies by name, for the command line."""

from __future__ import annotations

from ..errors import UsageError
from .base import Policy

POLICIES = ("expert", "clap", "rvt2")
# the run folders each policy is built from (the `clap evaluate` / `rollout` options of the same names)
POLICY_OPTIONS = {"expert": (), "clap": ("planner", "actor"), "rvt2": ("checkpoint",)}


def make_policy(name: str, **options) -> Policy:
    """options: planner, actor (run folders or "oracle") for clap; checkpoint (a run folder) for rvt2; device."""
    if name not in POLICIES:
        raise UsageError(f"unknown policy {name!r}; available: {', '.join(POLICIES)}")
    device = options.pop("device", "cpu")
    given = {k: v for k, v in options.items() if v is not None}
    missing = [f"--{k}" for k in POLICY_OPTIONS[name] if k not in given]
    extra = [f"--{k}" for k in given if k not in POLICY_OPTIONS[name]]
    if missing:
        raise UsageError(f"--policy {name} needs {' and '.join(missing)}")
    if extra:
        raise UsageError(f"{', '.join(extra)} do not apply to --policy {name}")
    if name == "expert":
        from .expert import ExpertPolicy
        return ExpertPolicy()
    from .clap import ClapPolicy, Rvt2Policy
    if name == "clap":
        try:
            return ClapPolicy(given["planner"], given["actor"], device=device)
        except ValueError as e:
            raise UsageError(str(e)) from None
    return Rvt2Policy(given["checkpoint"], device=device)
