"""Errors that reach the user as a clear message and an exit status, never a traceback."""

from __future__ import annotations


class RastergenError(Exception):
    """Base class; the CLI prints ``str(err)`` and exits with ``exit_code``."""

    exit_code = 1


class ConfigError(RastergenError):
    """Bad input: names the field, the value and what is allowed. Exit status 2."""

    exit_code = 2

    def __init__(self, problems: list[str], source: str | None = None) -> None:
        self.problems = list(problems)
        self.source = source
        head = f"invalid config {source}" if source else "invalid config"
        body = "\n".join(f"  - {p}" for p in self.problems)
        super().__init__(f"{head}:\n{body}")


class EnvironmentProblem(RastergenError):
    """Something the machine lacks (e.g. an EGL driver); says what to install."""

    exit_code = 3
