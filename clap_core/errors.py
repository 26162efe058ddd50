"""Errors a user can cause. The CLI turns each into one clear message and a non-zero exit."""


class ClapError(Exception):
    """A problem with the user's input (unknown task, missing file, bad value, corrupt data)."""

    exit_code = 1


class UnknownTaskError(ClapError):
    exit_code = 2


class CorruptDataError(ClapError):
    pass
