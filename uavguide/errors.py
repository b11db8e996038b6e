"""One exception root for the package; failure reasons as named values."""

from __future__ import annotations


class UavguideError(Exception):
    """Root of every error uavguide raises on purpose."""


class MissionError(UavguideError):
    """A mission file could not be loaded.

    ``problems`` holds one human-readable line per problem, each naming the file,
    the field and what is wrong, e.g. ``"m.yaml: path.type: unknown path type 'spline'"``.
    """

    def __init__(self, source: str, problems: list[str]):
        self.source = source
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


class PathError(UavguideError):
    """A path description is invalid (bad parameters, bad expression)."""


class LogError(UavguideError):
    """An MCAP log is missing, truncated or not a uavguide log."""
