"""`BufferedCall`: a CasADi Function evaluated through numpy arrays bound once.

Numerics per step are buffer calls only: the solvers are built in `reset`, inputs and
outputs are numpy arrays bound once to CasADi's function buffers (a DM conversion costs
tens of microseconds per argument).
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from mmbench.methods.base import Array

__all__ = ["BufferedCall"]


class BufferedCall:
    """A CasADi Function called through preallocated numpy buffers.

    Converting numpy arrays to DM and back costs tens of microseconds per argument; the
    buffer interface binds memory once, so a call is only the numeric evaluation.  Write
    inputs in place (`arg[name][:] = ...`), call, read `res[name]`.  `share_args`: read
    the inputs of another call of the same names; `bind`: read these arrays as inputs;
    `into`: write these outputs into these arrays (each contiguous, of the output's size).
    """

    def __init__(
        self,
        f: ca.Function,
        outputs: tuple[str, ...] | None = None,
        share_args: BufferedCall | None = None,
        bind: dict[str, Array] | None = None,
        into: dict[str, Array] | None = None,
    ) -> None:
        self.f = f
        self.buf, self._eval = f.buffer()
        self.arg: dict[str, Array] = {}
        self.res: dict[str, Array] = {}
        for i, name in enumerate(f.name_in()):
            # sharing: two solvers of the same problem read the same input arrays
            shared = share_args.arg.get(name) if share_args is not None else None
            if bind is not None and name in bind:  # e.g. another call's outputs
                shared = bind[name]
            self.arg[name] = shared if shared is not None else np.zeros(f.nnz_in(i))
            # call-arg: casadi's stub asks for the size in bytes, which its wrapper takes
            # from the buffer; arg-type: numpy's stubs give ndarray the buffer protocol
            # from Python 3.12 on
            self.buf.set_arg(i, memoryview(self.arg[name]))  # type: ignore[call-arg, arg-type]
        for i, name in enumerate(f.name_out()):
            if outputs is None or name in outputs:
                # `into`: write this output straight into the caller's (contiguous) array
                out = into.get(name) if into is not None else None
                self.res[name] = out if out is not None else np.zeros(f.nnz_out(i))
                self.buf.set_res(i, memoryview(self.res[name]))  # type: ignore[call-arg, arg-type]

    def __call__(self) -> None:
        self._eval()

    def stats(self) -> dict[str, Any]:
        return self.buf.stats()
