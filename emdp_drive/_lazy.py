"""Lazy package attributes: a package's public names imported from their submodules on first
use (PEP 562), so that importing the package stays cheap."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from importlib import import_module
from typing import Any

__all__ = ["lazy_getattr"]


def lazy_getattr(package: str, where: Mapping[str, str]) -> Callable[[str], Any]:
    """A module ``__getattr__`` for ``package``: ``name`` is read from its submodule
    ``where[name]`` (relative to ``package``, imported then), or is that submodule itself when
    ``where[name] == name``; any other name raises :class:`AttributeError`."""

    def __getattr__(name: str) -> Any:
        module = where.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        loaded = import_module(f".{module}", package)
        return loaded if module == name else getattr(loaded, name)

    return __getattr__
