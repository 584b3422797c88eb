"""CasADi functions compiled to C: CasADi's code generator and the system C compiler,
the libraries cached on disk.

`compile_functions` writes one C file holding a list of functions, compiles it into a
shared library and returns each function loaded from it (`ca.external`);
`compile_nlpsol` does the same for every function an `nlpsol` evaluates
(`generate_dependencies`) and returns the solver that loads them.  The solver's own
algorithm (sqpmethod, qrqp, IPOPT) is compiled code already; what the code generator
removes is the virtual machine that evaluates the problem's functions.

A library's file name is a hash of its C text, the compiler's identity and the flags,
so the second run of the same problem loads it from the cache in milliseconds, and any
change to the problem (robot, obstacle count, dt, weights) or the compiler compiles a
new one.  Two processes compiling the same library at once both succeed: each writes a
file of its own and renames it into place.  `compiler()` is None where no C
compiler exists (then the functions stay in CasADi's virtual machine, and `note` says
so in one line).
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import casadi as ca

__all__ = [
    "CACHE_ENV",
    "FLAGS",
    "Codegen",
    "CompileError",
    "cache_dir",
    "codegen_for",
    "compiler",
    "note_once",
]

CACHE_ENV = "MMBENCH_CACHE_DIR"  # where compiled libraries are kept (else ~/.cache/mmbench)
# -O1: the generated code is long straight-line arithmetic; higher levels compile it for
# longer, and the step is dominated by the QP solver, which is compiled code already
FLAGS = ("-O1", "-fPIC", "-shared")
COMPILE_TIMEOUT_S = 900.0
# generate_dependencies writes into the current folder: one generation at a time
_CWD_LOCK = threading.Lock()


def cache_dir() -> Path:
    """`$MMBENCH_CACHE_DIR`, else `$XDG_CACHE_HOME/mmbench/casadi` (~/.cache by default)."""
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "mmbench" / "casadi"


@functools.lru_cache(maxsize=1)
def compiler() -> tuple[str, str] | None:
    """The C compiler ($CC, else gcc, else cc) and its `--version` line; None if none."""
    for name in (os.environ.get("CC"), "gcc", "cc"):
        path = shutil.which(name) if name else None
        if path is None:
            continue
        try:
            out = subprocess.run([path, "--version"], capture_output=True, text=True, timeout=30)
        except (OSError, subprocess.SubprocessError):
            continue
        if out.returncode == 0:
            return path, (out.stdout.splitlines() or [""])[0]
    return None


_NOTED: set[str] = set()


def note_once(text: str) -> None:
    """`text` on stderr, once per process."""
    if text not in _NOTED:
        _NOTED.add(text)
        print(text, file=sys.stderr)


def codegen_for(enabled: bool, method: str) -> Codegen | None:
    """A `Codegen` when the settings ask for one (`enabled`) and a C compiler exists;
    else None, with a one-line note on stderr (once per process) when it is missing."""
    if not enabled:
        return None
    if compiler() is None:
        note_once(
            f"{method}: no C compiler found (set CC or install gcc): the problem's "
            "functions run in CasADi's virtual machine, slower"
        )
        return None
    return Codegen()


class CompileError(RuntimeError):
    """The C compiler failed on generated code; the message keeps its last lines."""


@dataclass
class Codegen:
    """Compiles and loads; counts what it did, for the method's setup report.

    Attributes:
        compiled: Libraries compiled by this object (not found in the cache).
        loaded: Libraries loaded from the cache.
        compile_s: Time spent generating and compiling [s].
    """

    compiled: list[str] = field(default_factory=list)
    loaded: list[str] = field(default_factory=list)
    compile_s: float = 0.0

    def compile_functions(self, name: str, functions: Sequence[ca.Function]) -> list[ca.Function]:
        """`functions` compiled into one library `name`, each loaded from it."""

        def write(folder: Path) -> Path:
            gen = ca.CodeGenerator(f"{name}.c", {"with_header": False})
            for f in functions:
                gen.add(f)
            gen.generate(str(folder) + os.sep)
            return folder / f"{name}.c"

        lib = self._library(name, write)
        return [ca.external(f.name(), str(lib)) for f in functions]

    def compile_nlpsol(
        self, library: str, plugin: str, solver: ca.Function, opts: dict[str, Any]
    ) -> ca.Function:
        """The solver `nlpsol(solver.name(), plugin, <library>, opts)` evaluating the
        compiled functions of `solver` (an nlpsol of the same problem, built from its
        expressions).  Solvers that evaluate the same functions, given the same `library`
        name, share one library."""

        def write(folder: Path) -> Path:
            with _CWD_LOCK, contextlib.chdir(folder):
                solver.generate_dependencies(f"{library}.c")
            return folder / f"{library}.c"

        return ca.nlpsol(solver.name(), plugin, str(self._library(library, write)), opts)

    def _library(self, name: str, write: Callable[[Path], Path]) -> Path:
        found = compiler()
        if found is None:
            raise CompileError("no C compiler found (set CC, or install gcc)")
        cc, version = found
        t0 = time.perf_counter()
        with tempfile.TemporaryDirectory(prefix="mmbench-cg-") as tmp:
            source = write(Path(tmp))
            text = source.read_bytes()
            key = hashlib.sha256(b"\0".join([text, version.encode(), " ".join(FLAGS).encode()]))
            lib = cache_dir() / f"{name}_{key.hexdigest()[:24]}.so"
            if lib.exists():
                self.loaded.append(lib.name)
                return lib
            part = lib.with_name(f".{lib.name}.{os.getpid()}.{threading.get_ident()}")
            cmd = [cc, *FLAGS, str(source), "-o", str(part), "-lm"]
            try:
                lib.parent.mkdir(parents=True, exist_ok=True)
                out = subprocess.run(cmd, capture_output=True, text=True, timeout=COMPILE_TIMEOUT_S)
                if out.returncode == 0:
                    os.replace(part, lib)
            except subprocess.TimeoutExpired:
                raise CompileError(
                    f"{cc} took over {COMPILE_TIMEOUT_S:.0f} s on {name}.c"
                ) from None
            except OSError as exc:  # the cache folder cannot be made or written
                raise CompileError(f"{name}.c not compiled into {lib.parent}: {exc}") from None
            finally:
                with contextlib.suppress(OSError):
                    part.unlink(missing_ok=True)
            if out.returncode != 0:
                tail = " | ".join(out.stderr.strip().splitlines()[-3:])
                raise CompileError(f"{cc} failed on {name}.c (exit {out.returncode}): {tail}")
        self.compiled.append(lib.name)
        self.compile_s += time.perf_counter() - t0
        return lib
