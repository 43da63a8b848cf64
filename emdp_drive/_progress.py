"""The one progress-bar helper: a tqdm bar when asked for and tqdm is installed, else a bar
that does nothing, so callers never branch on either; :class:`PlannedBar` is one such bar over
the phases of a longer run (the demo), its total their planned work."""

from __future__ import annotations

import time
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

__all__ = ["NoBar", "Phase", "PlannedBar", "optional_bar", "progress_bar", "progress_iter"]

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

    def write(self, text: str) -> None:
        print(text, flush=True)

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


@dataclass(frozen=True, slots=True)
class Phase:
    """One phase of a run that :class:`PlannedBar` shows.

    Attributes:
        name: what the bar's description says while the phase runs.
        units: its work in its own unit (PPO timesteps, episodes, logs), >= 0.
        cost: bar units per one of its units (> 0): the measured time of one of its units
            against the others', so that every bar unit takes about as long and the ETA holds.
    """

    name: str
    units: int
    cost: float = 1.0

    @property
    def work(self) -> float:
        """Its share of the bar: ``units * cost``."""
        return self.units * self.cost


class PlannedBar:
    """One bar, with its ETA, over the phases of a run: its total is the sum of their
    :attr:`Phase.work`. :meth:`start` names the phase that runs (the description reads
    ``k/n name``) and :meth:`update` advances it by units of that phase, never beyond its
    share; a phase that ends short, or is skipped, is filled when a later one starts (and
    everything at :meth:`close`), so the bar ends at its total. It is also what :class:`~emdp_drive.baselines.training.
    ProgressBar` and :func:`~emdp_drive.baselines.recipe.train_driving_ppo` advance by the
    timesteps they train. ``counted`` [name -> units] is what each phase was given and
    ``seconds`` [name -> s] how long each one that ran took.
    """

    def __init__(self, phases: Sequence[Phase], enabled: bool = True, **kwargs: Any) -> None:
        self.phases = tuple(phases)
        names = [phase.name for phase in self.phases]
        if len(set(names)) != len(names) or not names:
            raise ValueError(f"PlannedBar: the phases need distinct names, got {names}")
        if any(phase.units < 0 or not phase.cost > 0 for phase in self.phases):
            raise ValueError("PlannedBar: every phase needs units >= 0 and cost > 0")
        self.total = float(sum(phase.work for phase in self.phases))
        self.n = 0.0
        self.counted = dict.fromkeys(names, 0.0)
        self.seconds: dict[str, float] = {}
        self.current: Phase | None = None
        self._started = 0.0
        self._done_before = 0.0  # bar units of the phases planned before the current one
        kwargs.setdefault(
            "bar_format", "{desc}{percentage:3.0f}%|{bar}| [{elapsed}<{remaining}]{postfix}"
        )
        self.bar = progress_bar(enabled, total=self.total, **kwargs)

    def start(self, name: str) -> None:
        """Fill what is left of the current phase and start ``name``."""
        self._fill()
        index = next(k for k, phase in enumerate(self.phases) if phase.name == name)
        self.current = self.phases[index]
        self._done_before = sum(phase.work for phase in self.phases[:index])
        self._advance_to(self._done_before)
        self._started = time.perf_counter()
        self.bar.set_description(f"{index + 1}/{len(self.phases)} {name}", refresh=False)
        self.bar.set_postfix({}, refresh=True)

    def update(self, units: float = 1) -> None:
        """Advance the current phase by ``units`` of its own."""
        if self.current is None:
            raise ValueError("PlannedBar: start a phase before updating it")
        self.counted[self.current.name] += units
        done = min(self.counted[self.current.name], self.current.units) * self.current.cost
        self._advance_to(self._done_before + done)

    def set_postfix(self, values: dict[str, Any] | None = None, **kwargs: Any) -> None:
        """What the bar shows after its ETA (e.g. the last checkpoint's score)."""
        self.bar.set_postfix({**(values or {}), **kwargs})

    def write(self, text: str) -> None:
        """Print ``text`` above the bar (``print`` would land on the bar's line)."""
        self.bar.write(text)

    def close(self) -> None:
        """Fill the bar to its total and close it."""
        self._fill()
        self.current = None
        self._advance_to(self.total)
        self.bar.close()

    def _fill(self) -> None:
        if self.current is not None:
            self.seconds[self.current.name] = time.perf_counter() - self._started
            self._advance_to(self._done_before + self.current.work)

    def _advance_to(self, n: float) -> None:
        if n > self.n:
            self.bar.update(n - self.n)
            self.n = n
