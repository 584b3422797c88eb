"""Methods from outside the package: entry points, `package.module:Class` and
`path/to/file.py:Class`.

A method reference (what `--method` takes) is, besides a registered name:
  - a name an installed distribution registers under the entry-point group
    `mmbench.methods` (`[project.entry-points."mmbench.methods"] NAME = "pkg.mod:Class"`);
    the entry point's name is the method's name;
  - `package.module:Class`, an importable module (installed, or on PYTHONPATH);
  - `path/to/file.py:Class`, a Python file (relative to the current folder).

The class must be a `Method` subclass whose `Settings` is a frozen dataclass.  A class
given by module or file is named by its `name` attribute when it sets one (a string),
else by its class name in snake case (`MyController` -> `my_controller`).

Entry points are read once per process, only their names and values: a plugin's module
is imported only when its method is used or listed, and one that fails to import makes
that method unavailable with the reason (`bench list` shows it), never a crash.
`MMBENCH_DISABLE_PLUGINS=1` turns entry-point loading off (as pytest's
`PYTEST_DISABLE_PLUGIN_AUTOLOAD` does).

Each loaded class comes with its origin, the row's `method_origin`: the distribution and
its version (an entry point, or a module some installed distribution provides), or the
file's SHA-256.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import importlib
import importlib.util
import os
import re
import sys
from dataclasses import dataclass
from functools import cache
from importlib import metadata
from pathlib import Path
from types import ModuleType

from mmbench.methods.base import Method
from mmbench.methods.errors import MethodConfigError

__all__ = [
    "DISABLE_ENV",
    "ENTRY_POINT_GROUP",
    "Origin",
    "Plugin",
    "entry_points",
    "is_class_ref",
    "load_class_ref",
    "load_entry_point",
    "plugins_enabled",
]

ENTRY_POINT_GROUP = "mmbench.methods"
DISABLE_ENV = "MMBENCH_DISABLE_PLUGINS"
NAME_RE = re.compile(r"[a-z0-9_]{1,64}")
_FILE_MODULE_PREFIX = "mmbench_file_method_"


@dataclass(frozen=True)
class Origin:
    """Where a method's class comes from.

    Attributes:
        kind: "mmbench" (registered), "entry_point", "module" or "file".
        distribution: The installed distribution that provides it ("" if none does).
        version: That distribution's version ("" if none).
        module: The module's name (a file's: the file's own module name).
        file: A file method's path as given ("" otherwise).
        sha256: Of a file method's file ("" otherwise).
    """

    kind: str
    distribution: str = ""
    version: str = ""
    module: str = ""
    file: str = ""
    sha256: str = ""

    def text(self) -> str:
        """The row's `method_origin`: "mmbench 0.1.0", "entry point mypkg 1.2",
        "module mypkg.ctrl (mypkg 1.2)" or "file ctrl.py sha256:<64 hex>"."""
        dist = f"{self.distribution} {self.version}".strip()
        if self.kind == "mmbench":
            return dist
        if self.kind == "entry_point":
            return f"entry point {dist}"
        if self.kind == "module":
            return f"module {self.module}" + (f" ({dist})" if dist else "")
        return f"file {Path(self.file).name} sha256:{self.sha256}"

    def as_dict(self) -> dict[str, str]:
        return {k: v for k, v in dataclasses.asdict(self).items() if v}


@dataclass(frozen=True)
class Plugin:
    """An entry point of the group: its name and value, not yet imported.

    Attributes:
        name: The entry point's name: the method's name.
        value: "module:Class".
        distribution: The distribution that declares it, and its version.
        version: Its version.
        clash: Why it cannot be used ("" if it can): its name is a registered method's,
            another distribution declares the same name, or it is no valid name.
    """

    name: str
    value: str
    distribution: str
    version: str
    clash: str = ""


def plugins_enabled() -> bool:
    """Whether entry points are read: not when MMBENCH_DISABLE_PLUGINS is set to a
    non-empty value other than 0."""
    return os.environ.get(DISABLE_ENV, "").strip() in ("", "0")


def entry_points(registered: frozenset[str]) -> dict[str, Plugin]:
    """name -> the group's entry point of that name (none when plugins are disabled); an
    entry point whose name is a registered method's, or declared twice, keeps why."""
    if not plugins_enabled():
        return {}
    return _scan(registered)


@cache
def _scan(registered: frozenset[str]) -> dict[str, Plugin]:
    found: dict[str, list[Plugin]] = {}
    for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
        dist = ep.dist.metadata["Name"] if ep.dist is not None else ""
        version = ep.dist.version if ep.dist is not None else ""
        found.setdefault(ep.name, []).append(Plugin(ep.name, ep.value, dist, version))
    out: dict[str, Plugin] = {}
    for name, plugins in found.items():
        first = plugins[0]
        if name in registered:
            why = (
                f"entry point {name!r} of {first.distribution} clashes with the registered "
                f"method {name!r}; rename the entry point"
            )
        elif len({(p.distribution, p.value) for p in plugins}) > 1:
            dists = ", ".join(sorted(p.distribution for p in plugins))
            why = f"entry point {name!r} is declared by several distributions ({dists})"
        elif not NAME_RE.fullmatch(name):
            why = (
                f"entry point {name!r} of {first.distribution}: a method name is [a-z0-9_]{{1,64}}"
            )
        else:
            why = ""
        out[name] = dataclasses.replace(first, clash=why)
    return out


def load_entry_point(plugin: Plugin) -> tuple[type[Method], Origin]:
    """The class an entry point names; `MethodConfigError` with the reason if it cannot
    be imported or is not a method."""
    if plugin.clash:
        raise MethodConfigError(plugin.clash)
    where = f"entry point {plugin.name!r} of {plugin.distribution} ({plugin.value})"
    module_name, _, attr = plugin.value.partition(":")
    module = _import(module_name, where)
    cls = _attribute(module, attr.strip(), where)
    origin = Origin("entry_point", plugin.distribution, plugin.version, module_name)
    return cls, origin


def is_class_ref(ref: str) -> bool:
    """Whether `ref` names a class (`module:Class` or `file.py:Class`), not a name."""
    return ":" in ref


def load_class_ref(ref: str) -> tuple[type[Method], Origin]:
    """The class of `package.module:Class` or `path/to/file.py:Class`, and its origin."""
    target, _, attr = ref.rpartition(":")
    if not target or not attr.isidentifier():
        raise MethodConfigError(
            f"method {ref!r}: a method from outside is package.module:Class or "
            "path/to/file.py:Class"
        )
    if target.endswith(".py"):
        module, origin = _load_file(target, ref)
    else:
        module = _import(target, f"method {ref!r}")
        dist, version = _distribution_of(target)
        origin = Origin("module", dist, version, target)
    return _attribute(module, attr, f"method {ref!r}"), origin


def _load_file(path_text: str, ref: str) -> tuple[ModuleType, Origin]:
    path = Path(path_text)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise MethodConfigError(
            f"method {ref!r}: cannot read {path_text}: {exc.strerror or exc}"
        ) from None
    sha = hashlib.sha256(data).hexdigest()
    stem = re.sub(r"\W", "_", path.stem)
    name = f"{_FILE_MODULE_PREFIX}{stem}_{sha[:12]}"
    module = sys.modules.get(name)
    if module is None:
        spec = importlib.util.spec_from_file_location(name, path.resolve())
        if spec is None or spec.loader is None:
            raise MethodConfigError(f"method {ref!r}: {path_text} is not a Python file")
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module  # before it runs: its dataclasses look themselves up
        try:
            spec.loader.exec_module(module)
        except Exception as exc:
            del sys.modules[name]
            raise MethodConfigError(
                f"method {ref!r}: {path_text} failed to import: {type(exc).__name__}: {exc}"
            ) from None
    return module, Origin("file", module=name, file=path_text, sha256=sha)


def _import(module_name: str, where: str) -> ModuleType:
    try:
        return importlib.import_module(module_name)
    except Exception as exc:  # a plugin's bug is its unavailability, never bench's crash
        raise MethodConfigError(
            f"{where} is unavailable: import of {module_name} failed: {type(exc).__name__}: {exc}"
        ) from None


def _attribute(module: ModuleType, attr: str, where: str) -> type[Method]:
    cls = getattr(module, attr, None)
    if cls is None:
        raise MethodConfigError(f"{where}: {module.__name__} has no {attr!r}")
    if not isinstance(cls, type) or not issubclass(cls, Method):
        raise MethodConfigError(f"{where}: {attr} is not a subclass of mmbench's Method")
    settings = getattr(cls, "Settings", None)
    if not (
        isinstance(settings, type)
        and dataclasses.is_dataclass(settings)
        and settings.__dataclass_params__.frozen  # type: ignore[attr-defined]
    ):
        raise MethodConfigError(f"{where}: {attr}.Settings must be a frozen dataclass")
    return cls


def class_name(cls: type[Method]) -> str:
    """A class method's name: its `name` attribute, else its class name in snake case."""
    own = getattr(cls, "name", None)
    if isinstance(own, str):
        return own
    return re.sub(r"(?<=[a-z0-9])(?=[A-Z])|(?<=[A-Z])(?=[A-Z][a-z])", "_", cls.__name__).lower()


def _distribution_of(module_name: str) -> tuple[str, str]:
    """(distribution, version) of the installed distribution providing the module's
    top-level package, ("", "") if none does."""
    return _distribution_of_package(module_name.split(".", 1)[0])


@functools.cache
def _distribution_of_package(top: str) -> tuple[str, str]:
    """`_distribution_of` for a top-level package, once per process: the scan of every
    installed distribution's files behind `packages_distributions` took about 0.5 s, and
    it was made for every run of a `package.module:Class` method."""
    dists = metadata.packages_distributions().get(top) or []
    if not dists:
        return "", ""
    try:
        return dists[0], metadata.version(dists[0])
    except metadata.PackageNotFoundError:
        return dists[0], ""
