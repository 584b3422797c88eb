"""A trace file on its own: numpy's `.npz` (`traces.encode_trace`'s bytes) written whole,
and read back (or the older gzip CSV).  Below `traces` and `columnar_traces`, which both
keep trace files."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

TRACE_SUFFIX = ".npz"  # what `traces.save_trace` writes; `load_trace` also reads ".csv.gz"
OLD_TRACE_SUFFIX = ".csv.gz"


def write_whole(path: Path, data: bytes) -> None:
    """`data` as the file `path`, written to a temporary name and renamed (whole)."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=TRACE_SUFFIX)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def read_trace_file(path: Path) -> pd.DataFrame:
    """A trace file as a DataFrame: `.npz` (columns in their stored order and dtypes) or
    the older gzip CSV."""
    if str(path).endswith(OLD_TRACE_SUFFIX):
        return pd.read_csv(path)
    with np.load(path, allow_pickle=False) as data:
        return pd.DataFrame({name: data[name] for name in data.files})
