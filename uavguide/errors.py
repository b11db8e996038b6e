"""One exception root for the package, one class per layer.

The command line maps them to exit codes (``uavguide.cli.main``): bad input, a mission, path,
campaign or aircraft file that cannot be used, is exit 2 (``MissionError``, ``PathError``,
``LogError`` for a log that cannot be read); a failure while running, the simulator's or the
link's, is exit 1 (``SimError``, ``LinkError``).  Every class derives from ``UavguideError``,
which the CLI treats as bad input when nothing more specific applies.
"""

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


class SimError(UavguideError):
    """The simulator failed while flying (a model that cannot be trimmed or stepped, a flight
    the loop cannot go on with): a runtime failure, exit 1."""


class LinkError(UavguideError):
    """The MAVLink side failed while running (no vehicle answering, a failed mission exchange):
    a runtime failure, exit 1.  (A connection that cannot be opened at all, a bad address or
    port, is bad input: a plain UavguideError, exit 2.)"""
