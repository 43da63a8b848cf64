"""The terms the compiled step computes itself: one table, :data:`COMPILED_TERMS`, by the name
each built-in term class is registered under, with how to pack its parameters into the
``_fused.Term`` vector. :class:`~emdp_drive.envs.task.DrivingTask` plans its terms from it and
:class:`~emdp_drive.envs.fused_backend.FusedBackend` packs them; any other term runs in NumPy
beside the compiled step, on the same transition."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..core import LogDistance
from ..registry import TERMS
from ..shaping import CollisionTermination, DivergenceTermination, ProximityCost
from . import _fused

__all__ = ["COMPILED_TERMS", "CompiledTerm", "compiled_role"]


def _log_distance_fits(term: LogDistance) -> bool:
    """The compiled log distance weighs (x, y, heading, speed) with the heading wrapped."""
    weights, angular = term.weights, term.angular
    if (weights is not None and len(weights) != 4) or (
        angular is not None and tuple(angular) != (False, False, True, False)
    ):
        return False
    return not (angular is None and weights is not None and weights[2] != 0)


def _pack_log(term: LogDistance | None, slots: np.ndarray) -> None:
    T = _fused.Term
    weights = (1.0, 1.0, 1.0, 1.0) if term is None or term.weights is None else term.weights
    slots[[T.LOG_WX, T.LOG_WY, T.LOG_WH, T.LOG_WV]] = weights
    slots[T.LOG_SCALE] = 0.0 if term is None else term.scale
    slots[T.LOG_ON] = float(term is not None)


def _pack_proximity(term: ProximityCost | None, slots: np.ndarray) -> None:
    T = _fused.Term
    slots[T.PROX_ON] = float(term is not None)
    if term is not None:
        slots[T.PROX_MIN_GAP] = term.min_gap
        slots[T.PROX_HEADWAY] = term.time_headway
        slots[T.PROX_MIN_LAT] = term.min_lateral_gap
        slots[T.PROX_LAT_MARGIN] = term.lateral_margin
        slots[T.PROX_WEIGHT] = term.weight


def _pack_collision(term: CollisionTermination | None, slots: np.ndarray) -> None:
    slots[_fused.Term.COLLISION_ON] = float(term is not None)


def _pack_divergence(term: DivergenceTermination | None, slots: np.ndarray) -> None:
    slots[_fused.Term.DIVERGENCE_ON] = float(term is not None)
    slots[_fused.Term.DIV_MAX] = np.inf if term is None else term.max_distance


@dataclass(frozen=True)
class CompiledTerm:
    """A term the compiled step computes itself.

    Attributes:
        kind: ``"reward"`` or ``"termination"``.
        role: its name in the compiled step (``_fused.Term`` slots and code) and in ``roles``.
        pack: writes its parameters into the ``_fused.Term`` vector (given None when the task
            has no such term: the role is then off).
        fits: whether an instance has the compiled form (None: every instance does).
    """

    kind: str
    role: str
    pack: Callable[[Any, np.ndarray], None]
    fits: Callable[[Any], bool] | None = None


COMPILED_TERMS: dict[str, CompiledTerm] = {
    LogDistance.__name__: CompiledTerm("reward", "log", _pack_log, _log_distance_fits),
    ProximityCost.__name__: CompiledTerm("reward", "proximity", _pack_proximity),
    CollisionTermination.__name__: CompiledTerm("termination", "collision", _pack_collision),
    DivergenceTermination.__name__: CompiledTerm("termination", "divergence", _pack_divergence),
}
"""The terms the compiled step computes itself, in one place: the name a built-in term class is
registered under (:data:`emdp_drive.registry.TERMS`, whose built-in names cannot be taken) ->
:class:`CompiledTerm`. A term is matched by its exact class (``TERMS.name_of(type(term))``), so
a subclass, a user's term or an instance whose ``fits`` fails runs beside the compiled step, in
NumPy on the same transition (``DrivingTask._fused_plan``)."""


def compiled_role(term: Any, kind: str) -> str | None:
    """The compiled step's role for ``term`` of ``kind`` (``"reward"`` / ``"termination"``):
    its exact class must be a built-in one of :data:`COMPILED_TERMS` whose ``fits`` holds;
    None otherwise (it then runs in NumPy)."""
    entry = COMPILED_TERMS.get(TERMS.name_of(type(term)) or "")
    if entry is None or entry.kind != kind:
        return None
    return entry.role if entry.fits is None or entry.fits(term) else None
