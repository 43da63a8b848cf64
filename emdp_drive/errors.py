"""The library's exceptions: every user-facing error names the file or object, the field and a fix."""

from __future__ import annotations

import re
from importlib import import_module
from types import ModuleType
from typing import Any

import numpy as np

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


def import_extra(module: str, message: str) -> ModuleType:
    """The module ``module`` (e.g. ``"torch"``), imported now; :class:`ConfigError` ``message``
    (which names the pip extra that installs it) when it is not installed."""
    try:
        return import_module(module)
    except ImportError as exc:
        raise ConfigError(message) from exc


def check_positive(owner: str, **values: Any) -> None:
    """:class:`ConfigError` ``"<owner>: '<name>' must be > 0, got <value>"`` for the first of
    ``values`` (keyword order) that is not a finite number > 0."""
    for name, value in values.items():
        if not (np.isfinite(value) and value > 0):
            raise ConfigError(f"{owner}: {name!r} must be > 0, got {value!r}")
