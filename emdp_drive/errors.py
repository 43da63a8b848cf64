"""The library's exceptions: every user-facing error names the file or object, the field and a fix."""

from __future__ import annotations

import re
from typing import Any

_NUMPY_REPR = re.compile(
    r"\bnp\.(?:float|int|uint|complex|bool|str_|bytes_|longdouble|clongdouble|datetime64|"
    r"timedelta64)\w*\(([^()]*)\)"
)
"""A NumPy scalar's repr (NumPy 2): ``np.float64(inf)``, ``np.str_('ego')``."""


def plain(message: str) -> str:
    """``message`` with NumPy scalar reprs shown as plain values: ``np.float64(inf)`` -> ``inf``,
    ``np.str_('ego')`` -> ``'ego'`` (a value formatted with ``!r`` or inside a list)."""
    return _NUMPY_REPR.sub(r"\1", message)


class EmdpError(Exception):
    """Base class of every error raised on purpose by emdp_drive. A message's NumPy scalar
    reprs are shown as plain values (:func:`plain`), whatever the code that formatted it."""

    def __init__(self, *args: Any) -> None:
        super().__init__(*(plain(arg) if isinstance(arg, str) else arg for arg in args))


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
