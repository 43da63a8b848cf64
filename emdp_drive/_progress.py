"""The one progress-bar helper: a tqdm bar when asked for and tqdm is installed, else a bar
that does nothing, so callers never branch on either."""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from typing import Any, TypeVar

__all__ = ["NoBar", "optional_bar", "progress_bar", "progress_iter"]

T = TypeVar("T")


class NoBar:
    """The do-nothing bar: ``update``, ``set_postfix``, ``set_description`` and ``close``."""

    def update(self, n: float = 1) -> None:
        pass

    def set_postfix(self, *args: Any, **kwargs: Any) -> None:
        pass

    def set_description(self, *args: Any, **kwargs: Any) -> None:
        pass

    def close(self) -> None:
        pass

    def __enter__(self) -> NoBar:
        return self

    def __exit__(self, *exc: object) -> None:
        pass


def progress_bar(enabled: bool, **kwargs: Any) -> Any:
    """``tqdm.auto.tqdm(**kwargs)`` when ``enabled`` and tqdm imports, else a :class:`NoBar`."""
    if not enabled:
        return NoBar()
    try:
        from tqdm.auto import tqdm
    except ImportError:
        return NoBar()
    return tqdm(**kwargs)


def progress_iter(iterable: Iterable[T], enabled: bool, **kwargs: Any) -> Iterator[T]:
    """``iterable`` with a bar over it when ``enabled`` (and tqdm imports)."""
    if enabled:
        try:
            from tqdm.auto import tqdm
        except ImportError:
            pass
        else:
            return iter(tqdm(iterable, **kwargs))
    return iter(iterable)


def optional_bar(enabled: bool, **kwargs: Any) -> Any | None:
    """The tqdm bar of :func:`progress_bar`, or None when there is none (for callers that do
    something else without a bar, e.g. read a child's output only to drive it)."""
    bar = progress_bar(enabled, **kwargs)
    return None if isinstance(bar, NoBar) else bar
