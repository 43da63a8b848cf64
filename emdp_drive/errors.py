"""The library's exceptions: every user-facing error names the file or object, the field and a fix."""

from __future__ import annotations


class EmdpError(Exception):
    """Base class of every error raised on purpose by emdp_drive."""


class LogFormatError(EmdpError, ValueError):
    """A log file or in-memory log is malformed (bad shape, non-finite values, wrong root...)."""


class ConfigError(EmdpError, ValueError):
    """A constructor argument or config field has an invalid value."""


class ActionError(EmdpError, ValueError):
    """An action passed to ``step`` has the wrong shape, dtype or a non-finite value."""


def where(source: str | None, field: str | None = None, line: int | None = None) -> str:
    """Format the ``file:line [field]`` prefix used in error messages."""
    parts = []
    if source:
        parts.append(str(source) + (f":{line}" if line is not None else ""))
    elif line is not None:
        parts.append(f"line {line}")
    if field:
        parts.append(f"field {field!r}")
    return ", ".join(parts) + ": " if parts else ""
