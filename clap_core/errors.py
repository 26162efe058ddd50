"""Errors a user can cause. The CLI turns each into one clear message and a non-zero exit."""


class ClapError(Exception):
    """A problem with the user's input (unknown task, missing file, bad value, corrupt data)."""

    exit_code = 1


class UsageError(ClapError):
    """A bad command line or config value: the user asked for something that cannot be done (exit status 2)."""

    exit_code = 2


class UnknownTaskError(UsageError):
    pass


class CorruptDataError(ClapError):
    pass


class SceneError(ClapError):
    """A task could not lay out the scene of a seed (its sampler found no arrangement). Deterministic for
    the seed, whatever the policy: collection skips the seed, evaluation scores the episode as failed."""
