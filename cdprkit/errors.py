"""Domain errors. The CLI turns each into one readable message and a non-zero exit."""

from __future__ import annotations


class CdprkitError(Exception):
    """Base class of every error cdprkit raises on purpose (bad input, tampered files, ...)."""


class GeometryError(CdprkitError):
    """A robot description is malformed or physically impossible.

    `problems` holds one line per problem, each naming the file, the line where known, and the
    field path (for example ``geometries/x.yaml:12: cables[3].anchor: expected 3 numbers, got 2``).
    """

    def __init__(self, problems: list[str]):
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


class PipelineError(CdprkitError):
    """A pipeline file is malformed, or a stage cannot run. `problems` holds one line per problem."""

    def __init__(self, problems: list[str] | str):
        self.problems = [problems] if isinstance(problems, str) else list(problems)
        super().__init__("\n".join(self.problems))


class BundleError(CdprkitError):
    """A solver bundle is missing, tampered with, truncated or written by an incompatible format."""


class LogError(CdprkitError):
    """A log (MCAP) cannot be read or written as asked: wrong channel, unknown cables, truncated file."""
