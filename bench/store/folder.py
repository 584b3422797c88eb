"""A results folder as a whole: checked before any work (`check_out_dir`), locked while
a file in it is rewritten (`folder_lock`), and its files replaced atomically
(`write_atomically`), so that a kill at any moment leaves each file whole.

`bench run`, `bench perf` and `bench report` each check their `--out` here before they
compute, measure or render anything; each owner of a file lists the parts of a folder
it writes (`Part`), with the check of the contents it will read back.
"""

from __future__ import annotations

import argparse
import fcntl
import os
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from mmbench.bench.errors import ResultsError, UsageError

LOCK_FILE = ".runs.lock"  # held while runs.csv or runs.meta.json is rewritten


@dataclass(frozen=True)
class Part:
    """A file or folder a command reads or writes in a results folder.

    Attributes:
        name: Its name inside the folder.
        folder: It is a folder (else a regular file).
        check: Validates its contents when it exists, called with the results folder
            (raises `ResultsError`); None when the command overwrites it unread.
    """

    name: str
    folder: bool = False
    check: Callable[[Path], object] | None = None


def out_folder(value: str) -> str:
    """argparse type of `--out` and `--in`: an empty path is refused (Path("") would be
    the current folder)."""
    if not value:
        raise argparse.ArgumentTypeError("an empty path is not a folder (give one, e.g. results/)")
    return value


def check_part(folder: Path, part: Part) -> None:
    """`ResultsError` if `part` exists in `folder` as the wrong kind of thing, or its
    contents do not pass its check."""
    path = Path(folder) / part.name
    if not path.exists() and not path.is_symlink():
        return
    if part.folder and not path.is_dir():
        raise ResultsError(f"{path}: is not a folder (bench keeps its {part.name} there)")
    if not part.folder:
        if path.is_dir():
            raise ResultsError(f"{path}: is a folder, expected a file")
        if not path.is_file():
            raise ResultsError(f"{path}: is not a regular file")
    if part.check is not None:
        part.check(Path(folder))


def check_out_dir(out_dir: Path, parts: tuple[Part, ...] = (), option: str = "--out") -> None:
    """Fail before any work if results cannot be written to `out_dir`: it must be, or be
    made, a folder that a file can be created in, and each of `parts` that exists there
    must be the right kind of thing with valid contents (a damaged file is refused, so
    that nothing is computed that could not be saved and nothing damaged is rewritten).

    The write probe has a name of its own (mkstemp), so any number of processes may check
    one folder at once.
    """
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise UsageError(f"{option} {out_dir}: exists and is not a folder")
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=out_dir, prefix=".write_test.")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise UsageError(
            f"{option} {out_dir}: cannot write there ({exc.strerror or exc})"
        ) from None
    for part in parts:
        check_part(out_dir, part)


@contextmanager
def folder_lock(out_dir: Path) -> Iterator[None]:
    """Hold the folder's exclusive lock (`LOCK_FILE`): one read-merge-write at a time."""
    path = Path(out_dir) / LOCK_FILE
    check_part(out_dir, Part(LOCK_FILE))
    try:
        lock = open(path, "a")  # noqa: SIM115 - held across the yield
    except OSError as exc:
        raise ResultsError(f"{path}: cannot open the lock file ({exc.strerror or exc})") from None
    with lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        yield


def write_atomically(path: Path, text: str) -> None:
    """Replace `path` by `text` in one step: a reader or a kill never sees half a file."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=path.suffix)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            os.chmod(tmp, 0o644)  # mkstemp's 0600 would make the file private
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
