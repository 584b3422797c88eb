"""The method registry: data.  A name maps to a module, a class and preset settings.

Modules are imported on first use; a module whose import fails (a missing optional
dependency such as pin-pink) makes its entries unavailable, with the reason kept, and
the rest of the package keeps working.  A named variant (`lm_net_paper`, `nmpc_ipopt`)
is an entry with the same class and other presets.

Every function here that takes a method takes a reference: a registered name, or a
method from outside the package (`methods.plugins`: an entry point's name,
`package.module:Class`, `path/to/file.py:Class`).  Once resolved, an outside method is
known by its name in this process too (`--set NAME.KEY`), and its entry keeps the
reference a worker process resolves it by.
"""

from __future__ import annotations

import dataclasses
import importlib
import math
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

import mmbench.methods.plugins as plugins
from mmbench.methods.base import Method
from mmbench.methods.errors import MethodConfigError


@dataclass(frozen=True)
class MethodEntry:
    """A registered method.

    Attributes:
        name: Registry key, [a-z0-9_]+.
        module: Module that defines the class.
        cls: Class name in that module.
        preset: Settings this entry fixes on top of the class defaults.
        description: One line for `bench list`.
        extra: The pip extra that provides an optional dependency, if any.
        ref: How a method from outside is given (`plugins`): the reference another
            process resolves it by (a file's made absolute); None for a registered one
            and for an entry point (found by its name).
        plugin: The entry point of an installed distribution, if it is one.
    """

    name: str
    module: str
    cls: str
    preset: dict[str, Any] = field(default_factory=dict)
    description: str = ""
    extra: str | None = None
    ref: str | None = None
    plugin: plugins.Plugin | None = None

    @property
    def outside(self) -> bool:
        """Whether the method comes from outside the package."""
        return self.ref is not None or self.plugin is not None


_ENTRIES = [
    MethodEntry(
        "lm_net",
        "mmbench.methods.lm_net",
        "LmNet",
        {},
        "the paper's operation network trained online by Levenberg-Marquardt (corrected rule)",
    ),
    MethodEntry(
        "lm_net_local",
        "mmbench.methods.lm_net",
        "LmNet",
        {"frame": "local"},
        "lm_net with the network in the base's frame: the extension past the paper's domain",
    ),
    MethodEntry(
        "lm_net_paper",
        "mmbench.methods.lm_net",
        "LmNet",
        {"rule": "paper"},
        "the paper's learning rule exactly as printed (expected to diverge)",
    ),
    MethodEntry(
        "nmpc",
        "mmbench.methods.nmpc.rti",
        "NmpcRti",
        {},
        "nonlinear MPC, the family's real-time pick: 1-3 SQP iterations a step on the "
        "condensed, move-blocked problem, DAQP",
    ),
    MethodEntry(
        "nmpc_ipopt",
        "mmbench.methods.nmpc",
        "Nmpc",
        {"solver": "ipopt"},
        "nonlinear MPC converged each step: IPOPT on the multiple-shooting problem",
    ),
    MethodEntry(
        "nmpc_ms",
        "mmbench.methods.nmpc",
        "Nmpc",
        {},
        "nonlinear MPC, one SQP iteration a step on the full multiple-shooting problem, "
        "qrqp with a PIQP retry",
    ),
    MethodEntry(
        "pink_ik",
        "mmbench.methods.pink_ik",
        "PinkIk",
        {},
        "Pink (pin-pink) QP differential IK as a peer, base sideways speed forbidden",
        extra="peers",
    ),
    MethodEntry(
        "pinv_nullspace",
        "mmbench.methods.pinv_nullspace",
        "PinvNullspace",
        {},
        "damped least squares + null-space obstacle, joint-limit and posture terms",
    ),
    MethodEntry(
        "qp_ik",
        "mmbench.methods.qp_ik",
        "QpIk",
        {},
        "QP differential IK with hard obstacle velocity dampers, OSQP through its own API",
    ),
    MethodEntry(
        "qp_ik_daqp",
        "mmbench.methods.qp_ik",
        "QpIk",
        {"solver": "daqp"},
        "qp_ik solved by DAQP through its own API, hot-started",
    ),
]

METHODS: dict[str, MethodEntry] = {e.name: e for e in _ENTRIES}

# names that were registered once and now mean another entry: an old command gets told
RENAMED = {"nmpc_rti": "it is nmpc since 2026-12-22 (the old nmpc is nmpc_ms)"}

_outside: dict[str, MethodEntry] = {}  # name -> a class reference resolved in this process
# (name, module, class, ref) -> the class loaded and its origin (keyed by the whole entry:
# a test may register another class under a name)
_classes: dict[tuple[str, str, str, str | None], tuple[type[Method], plugins.Origin]] = {}


def _plugins() -> dict[str, plugins.Plugin]:
    return plugins.entry_points(frozenset(METHODS))


def _outside_entry(ref: str) -> MethodEntry:
    """The entry of `package.module:Class` or `file.py:Class`, its class loaded."""
    cls, origin = plugins.load_class_ref(ref)
    name = plugins.class_name(cls)
    where = f"method {ref!r}"
    if not plugins.NAME_RE.fullmatch(name):
        raise MethodConfigError(
            f"{where}: its name {name!r} (the class's `name`, else its class name in snake "
            "case) must match [a-z0-9_]{1,64}"
        )
    if name in METHODS or name in _plugins():
        what = "a registered method" if name in METHODS else "an installed entry point"
        raise MethodConfigError(
            f"{where}: its name {name!r} is {what}'s; give the class another `name`"
        )
    target, _, attr = ref.rpartition(":")
    if origin.kind == "file":
        ref = f"{Path(target).resolve()}:{attr}"  # the same file from any folder, any worker
    known = _outside.get(name)
    if known is not None and known.ref != ref:
        raise MethodConfigError(
            f"{where}: its name {name!r} is already that of {known.ref!r}; give one "
            "class another `name`"
        )
    entry = MethodEntry(name, origin.module, attr, {}, _doc_line(cls), ref=ref)
    _outside[name] = entry
    _classes[_key(entry)] = (cls, origin)
    return entry


def _doc_line(cls: type) -> str:
    doc = (cls.__doc__ or "").strip()
    return doc.splitlines()[0] if doc else f"{cls.__module__}.{cls.__qualname__}"


def get_entry(ref: str) -> MethodEntry:
    """The entry of a method reference (module docstring); `MethodConfigError` if it
    names none."""
    if ref in METHODS:
        return METHODS[ref]
    if ref in _outside:
        return _outside[ref]
    if plugins.is_class_ref(ref):
        return _outside_entry(ref)
    plugin = _plugins().get(ref)
    if plugin is not None:
        module, _, cls = plugin.value.partition(":")
        return MethodEntry(ref, module.strip(), cls.strip(), {}, "", plugin=plugin)
    shown = ref if len(ref) <= 70 else f"{ref[:60]}..."
    if ref in RENAMED:
        raise MethodConfigError(f"unknown method {shown!r}: {RENAMED[ref]}")
    raise MethodConfigError(
        f"unknown method {shown!r} (available: {', '.join(all_names())}; or "
        "package.module:Class, path/to/file.py:Class)"
    )


def all_names() -> list[str]:
    """The registered methods and the installed entry points', sorted."""
    return sorted({*METHODS, *_plugins()})


def method_class(ref: str) -> type[Method]:
    """The class of a method; `MethodConfigError` if unknown or unavailable."""
    return _load(get_entry(ref))[0]


def method_origin(ref: str) -> plugins.Origin:
    """Where the method's class comes from: the row's `method_origin` (`plugins.Origin`)."""
    return _load(get_entry(ref))[1]


def loaded_origins() -> dict[str, dict[str, str]]:
    """name -> origin (`plugins.Origin.as_dict`) of every method this process has loaded,
    for runs.meta.json: a row's `method_origin` in full."""
    return {key[0]: origin.as_dict() for key, (_, origin) in sorted(_classes.items())}


def _key(entry: MethodEntry) -> tuple[str, str, str, str | None]:
    return entry.name, entry.module, entry.cls, entry.ref


def _load(entry: MethodEntry) -> tuple[type[Method], plugins.Origin]:
    key = _key(entry)
    if key in _classes:
        return _classes[key]
    if entry.plugin is not None:
        loaded = plugins.load_entry_point(entry.plugin)
        _classes[key] = loaded
        return loaded
    try:
        module = importlib.import_module(entry.module)
    except ImportError as exc:
        hint = f"; pip install 'mmbench[{entry.extra}]'" if entry.extra else ""
        raise MethodConfigError(f"method {entry.name!r} is unavailable: {exc}{hint}") from None
    loaded = (getattr(module, entry.cls), plugins.Origin("mmbench", "mmbench", _version()))
    _classes[key] = loaded
    return loaded


def _version() -> str:
    try:
        return metadata.version("mmbench")
    except metadata.PackageNotFoundError:  # a source tree never installed
        return "unknown"


def availability() -> dict[str, str | None]:
    """name -> None if available, else the reason it is not: the registered methods and
    the installed entry points' (each imported here: a broken one keeps its reason)."""
    out: dict[str, str | None] = {}
    for name in all_names():
        try:
            method_class(name)
            out[name] = None
        except MethodConfigError as exc:
            out[name] = str(exc)
    return out


def available_methods() -> list[str]:
    return [n for n, why in availability().items() if why is None]


def description(name: str) -> str:
    """`bench list`'s line of a method: the entry's, else its class's first doc line."""
    entry = get_entry(name)
    if not entry.outside:
        return entry.description
    try:
        return _doc_line(_load(entry)[0])
    except MethodConfigError:
        return f"an entry point of {entry.plugin.distribution if entry.plugin else '?'}"


# Coercion's own limits, before a settings class checks its ranges: a value is at most
# MAX_SETTING_CHARS characters (no setting needs more) and an integer fits in int64 (a
# larger one is no count of anything, and would make every message it is in huge).
MAX_SETTING_CHARS = 200
MAX_SETTING_INT = 2**63 - 1


def _shown(raw: Any) -> str:
    """`raw` as a message shows it: its repr, cut short when long."""
    text = (
        repr(raw)
        if not isinstance(raw, int) or abs(raw) < 10**40
        else f"<{raw.bit_length()}-bit int>"
    )
    return text if len(text) <= 40 else f"{text[:30]}... ({len(text)} characters)"


def _coerce(cls_name: str, key: str, raw: Any, default: Any) -> Any:
    if isinstance(raw, str) and len(raw) > MAX_SETTING_CHARS:
        raise MethodConfigError(
            f"setting {key}={_shown(raw)} for {cls_name}: at most {MAX_SETTING_CHARS} characters"
        )
    if isinstance(default, bool):
        if isinstance(raw, bool):
            return raw
        s = str(raw).lower()
        if s in ("1", "true", "yes", "on"):
            return True
        if s in ("0", "false", "no", "off"):
            return False
        raise MethodConfigError(
            f"setting {key}={_shown(raw)} for {cls_name}: must be true or false"
        )
    if isinstance(default, int):
        try:
            value = int(raw)
        except (TypeError, ValueError, OverflowError):  # int(inf) overflows
            raise MethodConfigError(
                f"setting {key}={_shown(raw)} for {cls_name}: must be an integer"
            ) from None
        if abs(value) > MAX_SETTING_INT:
            raise MethodConfigError(
                f"setting {key}={_shown(raw)} for {cls_name}: must be an integer within "
                "+-(2**63 - 1)"
            )
        return value
    if isinstance(default, float):
        try:
            number = float(raw)
        except (TypeError, ValueError, OverflowError):  # float(10**400) overflows
            raise MethodConfigError(
                f"setting {key}={_shown(raw)} for {cls_name}: must be a number"
            ) from None
        if not math.isfinite(number):
            raise MethodConfigError(
                f"setting {key}={_shown(raw)} for {cls_name}: must be a finite number"
            )
        return number
    return str(raw)


def make_settings(name: str, overrides: dict[str, Any] | None = None) -> Any:
    """Settings of method `name`: class defaults, then the entry's preset, then overrides.

    An unknown key is a `MethodConfigError` listing the valid ones; values are coerced to the
    type of the default, and the settings class may validate further in __post_init__.
    """
    entry = get_entry(name)
    name = entry.name
    settings_cls = method_class(name).Settings
    try:
        default = settings_cls()
    except (ValueError, TypeError) as exc:  # an outside method's Settings lacks a default
        raise MethodConfigError(
            f"method {name!r}: its Settings() must be valid with no argument: {exc}"
        ) from None
    defaults = {f.name: getattr(default, f.name) for f in dataclasses.fields(settings_cls)}
    values = dict(defaults)
    for source in (entry.preset, overrides or {}):
        for key, raw in source.items():
            if key not in defaults:
                valid = ", ".join(sorted(defaults)) or "(none)"
                raise MethodConfigError(
                    f"unknown setting {key!r} for method {name!r} (valid: {valid})"
                )
            values[key] = _coerce(name, key, raw, defaults[key])
    try:
        return settings_cls(**values)
    except (ValueError, TypeError) as exc:
        raise MethodConfigError(f"method {name!r}: {exc}") from None


def make_method(name: str, overrides: dict[str, Any] | None = None) -> Method:
    return method_class(name)(make_settings(name, overrides))
