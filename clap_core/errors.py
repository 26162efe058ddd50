"""Errors a user can cause. The CLI turns each into one clear message and a non-zero exit: 2 for a usage
error (the command as typed, or its config file, cannot be run), 1 for a failure while running."""


class ClapError(Exception):
    """A problem a user can act on (corrupt data, a failure while running): exit code 1."""

    exit_code = 1


class UsageError(ClapError, ValueError):
    """The input itself is wrong (a bad value, an unknown name, an output path that cannot be written): exit
    code 2, and nothing has been written. Also a ValueError, for code that builds configs directly."""

    exit_code = 2


class UnknownTaskError(UsageError):
    pass


class AmbiguousTaskError(UnknownTaskError):
    """Free text that several variations fit equally; `candidates` are their ids."""

    def __init__(self, message: str, candidates: tuple[str, ...] = ()):
        super().__init__(message)
        self.candidates = candidates


class CorruptDataError(ClapError):
    pass


class SceneError(ClapError):
    """A task could not lay out the scene of a seed (its sampler found no arrangement). Deterministic for
    the seed, whatever the policy: collection skips the seed, evaluation scores the episode as failed."""
