"""One registry for every extension point: log formats, ego kernels, reward and termination terms,
observation features, game ports, saved-policy kinds and model-file formats.

Each kind is one table, name -> object, filled three ways that the code reading it cannot tell
apart:

* **built in**: the module that defines the built-in ones (the kind's *home*, below) registers them
  when it is imported; the registry imports the home before its first lookup;
* **in code**: ``register_<kind>(name, obj)`` (one style for all kinds, the functions below; also
  exported by the top-level package);
* **installed**: an entry point of the kind's group, e.g. in the ``pyproject.toml`` of your
  package::

      [project.entry-points."emdp_drive.kernels"]
      DeltaKernel = "my_package.kernels:DeltaKernel"

  The registry reads the groups' names once per process (:mod:`importlib.metadata`, on the first
  lookup) and imports an entry point's module only when its name is first used.

==============  =========================  ================================  ===========================
kind            entry-point group          what is registered                home (built-in ones)
==============  =========================  ================================  ===========================
``format``      ``emdp_drive.formats``     an object with ``read(path,       ``emdp_drive.sources.detect``
                                           **options)`` and ``sniff(path,
                                           head)`` (e.g. a module)
``kernel``      ``emdp_drive.kernels``     an ego kernel class               ``emdp_drive.ego_kernel``
``term``        ``emdp_drive.terms``       a reward or termination term      ``emdp_drive.shaping``
                                           class
``feature``     ``emdp_drive.features``    an observation feature class      ``emdp_drive.features``
``game``        ``emdp_drive.games``       a ``GamePort`` class              ``emdp_drive.games``
``policy``      ``emdp_drive.policies``    ``loader(model, layout, where)``  ``emdp_drive.baselines``
                                           for a saved layout's ``policy``
                                           kind
``model``       ``emdp_drive.models``      an object with ``load(path)`` and ``emdp_drive.baselines``
                                           ``read_layout(path)`` for a
                                           model-file suffix (``".pt"``)
==============  =========================  ================================  ===========================

Persistence (:mod:`emdp_drive.layout`) stores a kernel, term or feature as its registered name plus
its parameters: the init fields of its parameters dataclass (a kernel registered with ``params=``,
by default the annotation of its ``__init__``'s ``params`` argument), of the component itself when
it is a dataclass, or none when its constructor takes no arguments. A class is found by what it is
(``type(obj) is registered class``), never by a base class.

Rules: names are non-empty strings without spaces (game names lower case: they make the gymnasium
id ``emdp_drive/<Title>-v0``); a built-in name cannot be taken; registering a name of your own
again replaces it; an entry point whose name is already registered is skipped (with a warning
when it would replace a built-in). This module imports nothing of the package but its errors:
the homes and entry points are imported by name, at the first lookup.
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.util
import inspect
import typing
import warnings
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

from .errors import ConfigError

__all__ = [
    "FEATURES",
    "FORMATS",
    "GAMES",
    "KERNELS",
    "KINDS",
    "MODELS",
    "POLICIES",
    "TERMS",
    "LogFormat",
    "ModelFormat",
    "Registry",
    "extensions",
    "from_parameters",
    "parameters",
    "register_feature",
    "register_format",
    "register_game",
    "register_kernel",
    "register_model_format",
    "register_policy",
    "register_term",
]

_UNLOADED: Any = object()


@dataclass(frozen=True, slots=True)
class LogFormat:
    """A log format of your own: ``read(path, **options)`` returns a
    :class:`~emdp_drive.driving_log.DrivingLog` (or a list of them); ``sniff(path, head)`` gets the
    file and its first 64 KiB [bytes] and says whether the file is in this format."""

    read: Callable[..., Any]
    sniff: Callable[[Any, bytes], bool]


@dataclass(frozen=True, slots=True)
class ModelFormat:
    """A model file of your own (by suffix): ``load(path)`` returns an object with
    ``predict(observation, deterministic=...)``; ``read_layout(path)`` returns the task layout's
    JSON object saved in it (:meth:`~emdp_drive.layout.TaskLayout.to_dict`) or None;
    ``description`` names it in messages ("BC policy")."""

    load: Callable[[Any], Any]
    read_layout: Callable[[Any], Any]
    description: str = "model"


@dataclass(slots=True)
class _Entry:
    name: str
    origin: str
    builtin: bool
    value: Any = _UNLOADED
    target: str | None = None  # "module:attr" of an entry not loaded yet
    options: dict[str, Any] = field(default_factory=dict)


class Registry:
    """One kind's table: name -> object (see the module docstring).

    Args:
        kind: the kind's name in messages (``"kernel"``).
        group: the entry-point group read for installed extensions.
        home: the module that registers the built-in ones when imported.
        check: ``check(name, value, options) -> (value, options)``: validates (and may adapt) what
            is registered, raising :class:`ConfigError` that names the fix.
        function: the registering function named in messages (``"register_kernel"``).
    """

    def __init__(
        self,
        kind: str,
        group: str,
        home: str,
        check: Callable[[str, Any, dict[str, Any]], tuple[Any, dict[str, Any]]],
        function: str,
        lower_case: bool = False,
    ) -> None:
        self.kind, self.group, self.home, self.function = kind, group, home, function
        self._check, self._lower_case = check, lower_case
        self._entries: dict[str, _Entry] = {}
        self._home_imported = False
        self._scanned = False
        self.on_register: Callable[[str], None] | None = None
        """Called with a name after each registration (games: the gymnasium id)."""

    def __repr__(self) -> str:
        return f"Registry({self.kind!r}, group={self.group!r}, names={list(self._entries)})"

    # -- filling ---------------------------------------------------------------------------------

    def register(
        self,
        name: str,
        value: Any,
        *,
        builtin: bool = False,
        origin: str | None = None,
        **options: Any,
    ) -> None:
        """Register ``value`` under ``name`` (see the module docstring's rules)."""
        self._check_name(name)
        if not builtin:
            self._import_home()
        self._refuse_builtin(name, builtin)
        value, options = self._check(name, value, options)
        previous = self._entries.get(name)
        if origin is None and previous is not None and previous.origin.startswith("entry point"):
            origin = previous.origin  # an installed module registering itself when loaded
        if origin is None:
            origin = f"built in ({self.home})" if builtin else f"registered by {_caller_module()}"
        self._entries[name] = _Entry(name, origin, builtin, value, None, options)
        if self.on_register is not None:
            self.on_register(name)

    def register_lazy(self, name: str, target: str, *, builtin: bool = True) -> None:
        """Register the object at ``target`` (``"module:attr"``), imported on its first use (the
        built-in game ports and policy loaders, whose modules are heavy)."""
        self._check_name(name)
        self._refuse_builtin(name, builtin)
        origin = f"built in ({target})" if builtin else f"registered ({target})"
        self._entries[name] = _Entry(name, origin, builtin, _UNLOADED, target)
        if self.on_register is not None:
            self.on_register(name)

    def unregister(self, name: str) -> None:
        """Remove a name of your own (tests, notebooks); built-in names stay."""
        entry = self._entries.get(name)
        if entry is not None and entry.builtin:
            raise ConfigError(f"{self.kind} {name!r} is built in and cannot be removed")
        self._entries.pop(name, None)

    # -- reading ---------------------------------------------------------------------------------

    def names(self, *, builtin: bool | None = None) -> list[str]:
        """The registered names, in registration order (``builtin`` True / False: only those)."""
        self._discover()
        return [
            n for n, e in self._entries.items() if builtin is None or e.builtin == bool(builtin)
        ]

    def __contains__(self, name: object) -> bool:
        self._discover()
        return name in self._entries

    def get(self, name: str, where: str | None = None) -> Any:
        """The object registered as ``name`` (imported now if it was registered lazily);
        :class:`ConfigError` naming ``where``, the known names and the fix when there is none."""
        self._discover()
        entry = self._entries.get(name)
        if entry is None:
            prefix = f"{where}: " if where else ""
            known = ", ".join(self._entries) or "none"
            raise ConfigError(
                f"{prefix}unknown {self.kind} {name!r} (registered: {known}); register it with "
                f"emdp_drive.{self.function}({name!r}, ...) or install the package that provides "
                f"it (entry point group {self.group!r})"
            )
        return self._load(entry)

    def options(self, name: str) -> dict[str, Any]:
        """What was registered with ``name`` besides the object (a kernel's ``params``)."""
        self.get(name)
        return dict(self._entries[name].options)

    def origin(self, name: str) -> str:
        """Where ``name`` came from: built in, registered by a module, or an entry point."""
        self._discover()
        return self._entries[name].origin

    def name_of(self, value: Any) -> str | None:
        """The name ``value`` (a class, or an object for the kinds that register objects) is
        registered under, by identity (a subclass is not its base class), or None."""
        self._discover()
        for entry in self._entries.values():
            if entry.value is not _UNLOADED and entry.value is value:
                return entry.name
        module = getattr(value, "__module__", None)
        qualname = getattr(value, "__qualname__", None)
        for entry in list(self._entries.values()):
            if entry.value is _UNLOADED and entry.target == f"{module}:{qualname}":
                if self._load(entry) is value:
                    return entry.name
        return None

    def available(self, name: str) -> bool:
        """Whether ``name`` is registered and its module can be found (without importing it)."""
        self._discover()
        entry = self._entries.get(name)
        if entry is None:
            return False
        if entry.value is not _UNLOADED or entry.target is None:
            return True
        module = entry.target.split(":")[0]
        try:
            return importlib.util.find_spec(module) is not None
        except (ImportError, ValueError):
            return False

    def view(self) -> Mapping[str, Any]:
        """A read-only live mapping name -> object (objects imported on access)."""
        return _View(self)

    # -- internals -------------------------------------------------------------------------------

    def _check_name(self, name: Any) -> None:
        if not isinstance(name, str) or not name or any(c.isspace() for c in name):
            raise ConfigError(
                f"{self.function}: name {name!r} must be a non-empty string without spaces"
            )
        if self._lower_case and not (name.replace("_", "").isalnum() and name == name.lower()):
            raise ConfigError(
                f"{self.function}: name {name!r} must be lower case letters, digits and '_' "
                f"(it makes the gymnasium id emdp_drive/{name.title()}-v0)"
            )

    def _refuse_builtin(self, name: str, builtin: bool) -> None:
        entry = self._entries.get(name)
        if entry is not None and entry.builtin and not builtin:
            raise ConfigError(
                f"{self.function}: {self.kind} name {name!r} is built in ({entry.origin}); choose "
                "another name"
            )

    def _import_home(self) -> None:
        if not self._home_imported:
            self._home_imported = True
            importlib.import_module(self.home)

    def _discover(self) -> None:
        """Import the home (built-in ones), then read the entry points' names (once)."""
        self._import_home()
        if self._scanned:
            return
        self._scanned = True
        for point in _entry_points(self.group):
            entry = self._entries.get(point.name)
            origin = f"entry point {point.name} = {point.value}" + _dist_label(point)
            if entry is not None:
                if entry.builtin:
                    _warn(
                        f"{origin}: {self.kind} name {point.name!r} is built in; the entry point "
                        "is ignored (rename it)"
                    )
                continue
            self._entries[point.name] = _Entry(point.name, origin, False, _UNLOADED, point.value)
            if self.on_register is not None:
                self.on_register(point.name)

    def _load(self, entry: _Entry) -> Any:
        if entry.value is not _UNLOADED:
            return entry.value
        assert entry.target is not None
        module_name, _, attr = entry.target.partition(":")
        try:
            value: Any = importlib.import_module(module_name.strip())
            for part in filter(None, attr.strip().split(".")):
                value = getattr(value, part)
        except Exception as exc:  # a broken extension names itself, not a traceback in ours
            raise ConfigError(
                f"{self.kind} {entry.name!r} ({entry.origin}) cannot be imported "
                f"({type(exc).__name__}: {exc}); fix or uninstall the package that provides it"
            ) from None
        value, options = self._check(entry.name, value, dict(entry.options))
        entry.value, entry.options = value, options
        return value


class _View(Mapping[str, Any]):
    """The live mapping of :meth:`Registry.view`."""

    def __init__(self, registry: Registry) -> None:
        self._registry = registry

    def __getitem__(self, name: str) -> Any:
        if name not in self._registry:
            raise KeyError(name)
        return self._registry.get(name)

    def __iter__(self) -> Iterator[str]:
        return iter(self._registry.names())

    def __len__(self) -> int:
        return len(self._registry.names())

    def __repr__(self) -> str:
        return f"<{self._registry.kind} registry: {', '.join(self._registry.names())}>"


_POINTS: Any = None


def _entry_points(group: str) -> list[Any]:
    """The entry points of ``group`` (every group read in one pass, once per process), one per
    name (the first found on ``sys.path``)."""
    global _POINTS
    if _POINTS is None:
        from importlib.metadata import entry_points

        _POINTS = entry_points()
    out: dict[str, Any] = {}
    for point in _POINTS.select(group=group):
        if point.name in out and out[point.name].value != point.value:
            _warn(
                f"entry point group {group!r}: two packages define {point.name!r} "
                f"({out[point.name].value}, {point.value}); the first is used"
            )
        out.setdefault(point.name, point)
    return list(out.values())


def rescan() -> None:
    """Read the entry points again (after installing a package into a running process)."""
    global _POINTS
    _POINTS = None
    for registry in KINDS.values():
        registry._scanned = False


def _dist_label(point: Any) -> str:
    dist = getattr(point, "dist", None)
    return f" (package {dist.name} {dist.version})" if dist is not None else ""


_WARNED: set[str] = set()


def _warn(message: str) -> None:
    if message not in _WARNED:
        _WARNED.add(message)
        warnings.warn(message, UserWarning, stacklevel=3)


def _caller_module() -> str:
    """The module that called a ``register_*`` function (for ``origin``)."""
    frame = inspect.currentframe()
    this = __name__
    while frame is not None:
        name = frame.f_globals.get("__name__", "?")
        if name != this:
            return str(name)
        frame = frame.f_back
    return "?"


# -- checks ----------------------------------------------------------------------------------------


def _takes_arguments(cls: type) -> bool:
    """Whether ``cls()`` needs arguments (so its parameters must be recorded to rebuild it)."""
    try:
        signature = inspect.signature(cls)
    except (TypeError, ValueError):
        return True
    return bool(signature.parameters)


def _params_annotation(cls: type) -> type | None:
    """The dataclass annotated on ``cls.__init__``'s ``params`` argument (``X | None`` too)."""
    try:
        hints = typing.get_type_hints(getattr(cls, "__init__"))  # noqa: B009 (mypy: unsound)
    except Exception:  # unresolvable annotations: the caller asks for params=
        return None
    hint = hints.get("params")
    candidates = typing.get_args(hint) or (hint,)
    found = [c for c in candidates if isinstance(c, type) and dataclasses.is_dataclass(c)]
    return found[0] if len(found) == 1 else None


def _need_class(kind: str, function: str, name: str, value: Any, members: tuple[str, ...]) -> None:
    if not isinstance(value, type):
        raise ConfigError(
            f"{function}({name!r}, ...): expected the {kind} class, got {value!r}; register the "
            "class (its parameters are recorded per instance)"
        )
    missing = [m for m in members if not callable(getattr(value, m, None))]
    if missing:
        raise ConfigError(
            f"{function}({name!r}, {value.__name__}): the class lacks {', '.join(missing)} of the "
            f"{kind} contract"
        )


def _need_recordable(function: str, name: str, value: type, extra: str = "") -> None:
    """A component must say what its parameters are: a dataclass, or no constructor arguments."""
    if dataclasses.is_dataclass(value) or callable(getattr(value, "spec", None)):
        return
    if _takes_arguments(value):
        raise ConfigError(
            f"{function}({name!r}, {value.__name__}): its constructor takes arguments, so a saved "
            f"model could not rebuild it; make it a frozen dataclass{extra}"
        )


def _check_format(name: str, value: Any, options: dict[str, Any]) -> tuple[Any, dict[str, Any]]:
    read: Any
    sniff: Any
    if isinstance(value, LogFormat):
        read, sniff = value.read, value.sniff
    else:
        read, sniff = getattr(value, "read", None), getattr(value, "sniff", None)
    if not callable(read) or not callable(sniff):
        raise ConfigError(
            f"register_format({name!r}, ...): 'reader' and 'sniff' must be callables (an entry "
            "point names an object with read(path, **options) and sniff(path, head))"
        )
    return LogFormat(read, sniff), options


def _check_kernel(name: str, value: Any, options: dict[str, Any]) -> tuple[Any, dict[str, Any]]:
    _need_class(
        "ego kernel",
        "register_kernel",
        name,
        value,
        ("forward", "scale_action", "normalise_action", "step", "inverse"),
    )
    params = options.get("params") or _params_annotation(value)
    if params is not None and not (isinstance(params, type) and dataclasses.is_dataclass(params)):
        raise ConfigError(
            f"register_kernel({name!r}, {value.__name__}): 'params' must be the dataclass of its "
            f"parameters, got {params!r}"
        )
    if params is None:
        _need_recordable(
            "register_kernel", name, value, ", or pass params=<the dataclass its __init__ takes>"
        )
    return value, {"params": params}


def _check_term(name: str, value: Any, options: dict[str, Any]) -> tuple[Any, dict[str, Any]]:
    _need_class("reward or termination term", "register_term", name, value, ("__call__",))
    _need_recordable("register_term", name, value)
    return value, options


def _check_feature(name: str, value: Any, options: dict[str, Any]) -> tuple[Any, dict[str, Any]]:
    _need_class("observation feature", "register_feature", name, value, ("__call__",))
    _need_recordable("register_feature", name, value)
    return value, options


def _check_game(name: str, value: Any, options: dict[str, Any]) -> tuple[Any, dict[str, Any]]:
    _need_class("game port", "register_game", name, value, ("play", "step_responsive"))
    return value, options


def _check_policy(name: str, value: Any, options: dict[str, Any]) -> tuple[Any, dict[str, Any]]:
    if not callable(value):
        raise ConfigError(
            f"register_policy({name!r}, ...): expected loader(model, layout, where) -> policy, "
            f"got {value!r}"
        )
    return value, options


def _check_model(name: str, value: Any, options: dict[str, Any]) -> tuple[Any, dict[str, Any]]:
    if not name.startswith(".") or name == ".zip":
        raise ConfigError(
            f"register_model_format: name {name!r} must be a file suffix such as '.onnx' ('.zip' "
            "is an SB3 model)"
        )
    load, read_layout = getattr(value, "load", None), getattr(value, "read_layout", None)
    if not callable(load) or not callable(read_layout):
        raise ConfigError(
            f"register_model_format({name!r}, ...): 'load' and 'read_layout' must be callables"
        )
    description = str(getattr(value, "description", "model"))
    return ModelFormat(load, read_layout, description), options


FORMATS = Registry(
    "log format",
    "emdp_drive.formats",
    "emdp_drive.sources.detect",
    _check_format,
    "register_format",
)
KERNELS = Registry(
    "kernel", "emdp_drive.kernels", "emdp_drive.ego_kernel", _check_kernel, "register_kernel"
)
TERMS = Registry("term", "emdp_drive.terms", "emdp_drive.shaping", _check_term, "register_term")
FEATURES = Registry(
    "feature", "emdp_drive.features", "emdp_drive.features", _check_feature, "register_feature"
)
GAMES = Registry(
    "game", "emdp_drive.games", "emdp_drive.games", _check_game, "register_game", lower_case=True
)
POLICIES = Registry(
    "policy kind", "emdp_drive.policies", "emdp_drive.baselines", _check_policy, "register_policy"
)
MODELS = Registry(
    "model format",
    "emdp_drive.models",
    "emdp_drive.baselines",
    _check_model,
    "register_model_format",
)
KINDS: dict[str, Registry] = {
    "format": FORMATS,
    "kernel": KERNELS,
    "term": TERMS,
    "feature": FEATURES,
    "game": GAMES,
    "policy": POLICIES,
    "model": MODELS,
}
"""Every kind's registry, by kind."""


# -- the register_* functions ----------------------------------------------------------------------


def register_format(
    name: str, reader: Callable[..., Any], sniff: Callable[[Any, bytes], bool]
) -> None:
    """Teach :func:`~emdp_drive.sources.detect.detect_format` (so ``load_log``,
    ``EgoReplayEnv(path)``, ``emdp-drive info``, ``eval`` and ``convert``) a log format:
    ``sniff(path, head)`` gets the file and its first 64 KiB and says whether the file is yours;
    ``reader(path, **options)`` returns a :class:`~emdp_drive.driving_log.DrivingLog` (or a list).
    Formats of your own are tried before the built-in ones, in registration order."""
    FORMATS.register(name, LogFormat(reader, sniff))


def register_kernel(name: str, kernel: type, *, params: type | None = None) -> None:
    """Register an ego kernel class, so a model trained with it saves and is rebuilt by
    ``emdp-drive eval``. ``params``: the dataclass its ``__init__`` takes (default: the annotation
    of its ``params`` argument; None when the kernel is itself a dataclass or takes no
    arguments)."""
    KERNELS.register(name, kernel, params=params)


def register_term(name: str, term: type) -> None:
    """Register a reward or termination term class (a dataclass, or one without constructor
    arguments), so saved layouts record it by name and rebuild it."""
    TERMS.register(name, term)


def register_feature(name: str, feature: type) -> None:
    """Register an observation feature class (a dataclass, or one without constructor
    arguments), so a model trained with it is evaluated with it (``emdp-drive eval``)."""
    FEATURES.register(name, feature)


def register_game(name: str, port: type) -> None:
    """Register a :class:`~emdp_drive.games.base.GamePort` class: ``make_game(name)``,
    ``GameEnv(name)`` and ``gym.make("emdp_drive/<Title>-v0")`` find it."""
    GAMES.register(name, port)


def register_policy(kind: str, loader: Callable[..., Any]) -> None:
    """Register how a saved layout's ``policy`` of ``kind`` acts: ``loader(model, layout,
    where)`` wraps the loaded network (``where``: the file, for messages)."""
    POLICIES.register(kind, loader)


def register_model_format(
    suffix: str,
    load: Callable[[Any], Any],
    read_layout: Callable[[Any], Any],
    description: str = "model",
) -> None:
    """Register a model file format by suffix (``".pt"`` is behaviour cloning's): ``load(path)``
    and ``read_layout(path)`` (the saved layout's JSON object, or None); ``description`` names
    it in messages."""
    MODELS.register(suffix, ModelFormat(load, read_layout, description))


# -- parameters: what a saved layout records of a component --------------------------------------


def parameters(component: Any, what: str) -> dict[str, Any]:
    """The JSON object of a component's parameters: the init fields of a dataclass (tuples as
    lists), ``{}`` for anything else (a class without constructor arguments); :class:`ConfigError`
    naming ``what`` and the field for a value JSON cannot hold."""
    if not dataclasses.is_dataclass(component) or isinstance(component, type):
        return {}
    out: dict[str, Any] = {}
    for item in dataclasses.fields(component):
        if item.init:
            out[item.name] = _json_value(getattr(component, item.name), what, item.name)
    return out


def from_parameters(cls: type, values: Any, what: str) -> Any:
    """``cls(**values)`` from :func:`parameters`' object (lists back to tuples);
    :class:`ConfigError` naming ``what`` for an unknown field or a value ``cls`` refuses."""
    if not isinstance(values, dict):
        raise ConfigError(f"{what}: parameters {values!r} must be a JSON object")
    if dataclasses.is_dataclass(cls):
        names = {f.name for f in dataclasses.fields(cls) if f.init}
        unknown = sorted(set(values) - names)
        if unknown:
            raise ConfigError(
                f"{what}: {cls.__name__} has no field {unknown[0]!r}; the model was saved by "
                "another version of its code"
            )
    options = {k: tuple(_tuples(v)) if isinstance(v, list) else v for k, v in values.items()}
    try:
        return cls(**options)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{what}: {cls.__name__}(**{values!r}) failed ({exc})") from None


def _tuples(values: list[Any]) -> list[Any]:
    return [tuple(_tuples(v)) if isinstance(v, list) else v for v in values]


def _json_value(value: Any, what: str, name: str) -> Any:
    if hasattr(value, "item") and callable(value.item) and getattr(value, "shape", None) == ():
        value = value.item()  # a NumPy scalar
    if value is None or isinstance(value, bool | int | float | str):
        return value
    if isinstance(value, list | tuple):
        return [_json_value(v, what, name) for v in value]
    raise ConfigError(
        f"{what}: field {name!r} holds {type(value).__name__}, which a saved layout cannot "
        "store; use numbers, strings, booleans or tuples of them"
    )


def extensions() -> dict[str, list[tuple[str, str]]]:
    """Every kind's ``(name, origin)`` pairs (what ``emdp-drive info --extensions`` prints)."""
    return {kind: [(n, r.origin(n)) for n in r.names()] for kind, r in KINDS.items()}
