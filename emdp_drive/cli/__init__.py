"""The ``emdp-drive`` command line: :mod:`.commands` (record / convert / info and the entry point
:func:`main`) and :mod:`.eval` (eval / fidelity)."""

from __future__ import annotations

from .commands import main

__all__ = ["main"]
