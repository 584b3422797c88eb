"""The method registry: data.  A name maps to a module, a class and preset settings.

Modules are imported on first use; a module whose import fails (a missing optional
dependency such as pin-pink) makes its entries unavailable, with the reason kept, and
the rest of the package keeps working.  A named variant (`lm_net_paper`, `nmpc_ipopt`)
is an entry with the same class and other presets.
"""

from __future__ import annotations

import dataclasses
import importlib
import math
from dataclasses import dataclass, field
from typing import Any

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
    """

    name: str
    module: str
    cls: str
    preset: dict[str, Any] = field(default_factory=dict)
    description: str = ""
    extra: str | None = None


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
        "mmbench.methods.nmpc",
        "Nmpc",
        {},
        "CasADi nonlinear MPC, real-time SQP, warm-started",
    ),
    MethodEntry(
        "nmpc_ipopt",
        "mmbench.methods.nmpc",
        "Nmpc",
        {"solver": "ipopt"},
        "CasADi nonlinear MPC solved by IPOPT to convergence",
    ),
    MethodEntry(
        "nmpc_rti",
        "mmbench.methods.nmpc.rti",
        "NmpcRti",
        {},
        "nmpc's real-time iteration condensed: single shooting, move blocking, DAQP",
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

_unavailable: dict[str, str] = {}


def method_class(name: str) -> type[Method]:
    """The class of a registered method; `MethodConfigError` if unknown or unavailable."""
    entry = get_entry(name)
    try:
        module = importlib.import_module(entry.module)
    except ImportError as exc:
        hint = f"; pip install 'mmbench[{entry.extra}]'" if entry.extra else ""
        raise MethodConfigError(f"method {name!r} is unavailable: {exc}{hint}") from None
    return getattr(module, entry.cls)


def get_entry(name: str) -> MethodEntry:
    try:
        return METHODS[name]
    except KeyError:
        raise MethodConfigError(
            f"unknown method {name!r} (available: {', '.join(sorted(METHODS))})"
        ) from None


def availability() -> dict[str, str | None]:
    """name -> None if available, else the reason it is not."""
    out: dict[str, str | None] = {}
    for name in sorted(METHODS):
        try:
            method_class(name)
            out[name] = None
        except MethodConfigError as exc:
            out[name] = str(exc)
    return out


def available_methods() -> list[str]:
    return [n for n, why in availability().items() if why is None]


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
    cls = method_class(name)
    settings_cls = cls.Settings
    defaults = {f.name: getattr(settings_cls(), f.name) for f in dataclasses.fields(settings_cls)}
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
