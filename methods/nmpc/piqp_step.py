"""`PiqpStep`: the real-time SQP step solved by PIQP, the retry of a rejected qrqp step.

qrqp (an active-set method that refactorises its KKT system at every active-set change)
is fast when the warm start's active set is nearly right, but next to an obstacle it can
run to its iteration limit, 0.45 ms an iteration here, and proxqp, the retry before
this one, took 13-50 ms on those steps (docs/methods/nmpc.md).  PIQP (a proximal
interior-point method with a sparse LDL^T factorisation) solves the same QP in a
bounded number of iterations, 10-20, about 1 ms here whatever the active set.

The step is the one sqpmethod takes with max_iter = 1: the Gauss-Newton QP at the warm
start x0, min 1/2 d'Hd + grad f'd s.t. the linearised constraints and the bounds, then
x1 = x0 + d (a full step) with the QP's multipliers.  It has the interface of a
`BufferedCall` of the solver (`arg`, `res`, `stats()`), so `Nmpc` accepts or rejects
it by the same tests, `qp_check` included.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np
import piqp
import scipy.sparse as sp

from mmbench.methods.base import Array
from mmbench.methods.common.buffered_call import BufferedCall
from mmbench.methods.common.qp import QpStatus, piqp_status
from mmbench.methods.nmpc.ocp import Ocp

__all__ = ["MAX_ITER", "PiqpStep", "qp_data_function"]

MAX_ITER = 50  # PIQP converges in 10-20 here; the limit bounds a step's work
BACKTRACK = (1.0, 0.5, 0.25, 0.125)  # step lengths tried, longest first


def qp_data_function(ocp: Ocp) -> ca.Function:
    """(x0, p) -> (P: the upper triangle of the Gauss-Newton Hessian, c: grad f, g,
    A: the dynamics rows of J_g, G: the obstacle rows of J_g), nonzeros in CCS order."""
    x, p, f, g = ocp.nlp["x"], ocp.nlp["p"], ocp.nlp["f"], ocp.nlp["g"]
    H = ocp.gn_hessian(x, p, 1.0, ca.SX.zeros(g.numel()))
    dyn = ocp.ig_dyn.ravel().tolist()
    obs = ocp.ig_obs.ravel().tolist()
    return ca.Function(
        "nmpc_qp_data",
        [x, p],
        [ca.triu(H), ca.gradient(f, x), g, ca.jacobian(g[dyn], x), ca.jacobian(g[obs], x)],
        ["x0", "p"],
        ["P", "c", "g", "A", "G"],
        {"cse": True},
    )


def _pattern(s: ca.Sparsity) -> tuple[np.ndarray, np.ndarray, tuple[int, int]]:
    """(indices, indptr, shape) of CasADi sparsity `s` as scipy's CSC (the same order)."""
    return np.array(s.row()), np.array(s.colind()), s.shape


class PiqpStep:
    """One real-time SQP step with PIQP, reading the inputs of `primary` (x0, p, lam_x0,
    lam_g0) and writing "x", "g", "lam_x", "lam_g" as the solver does ("f" is not
    computed: nothing reads it).  `data` and `g_fun` are `qp_data_function(ocp)` and
    (x, p) -> g, compiled or not."""

    def __init__(
        self,
        ocp: Ocp,
        data: ca.Function,
        g_fun: ca.Function,
        primary: BufferedCall,
        feas_tol: float,
    ) -> None:
        self.arg = primary.arg
        self._feas_tol = feas_tol
        self._dyn0 = ocp.ig_dyn[0]
        self._data = BufferedCall(data, bind={"x0": self.arg["x0"], "p": self.arg["p"]})
        self._sp = {k: _pattern(data.sparsity_out(k)) for k in ("P", "A", "G")}
        self._dyn, self._obs = ocp.ig_dyn.ravel(), ocp.ig_obs.ravel()
        self._lbx, self._ubx = ocp.lbx, ocp.ubx
        self._lbg_obs = ocp.lbg[self._obs]
        n_x, n_g = len(ocp.lbx), len(ocp.lbg)
        x1 = np.zeros(n_x)
        self._g = BufferedCall(g_fun, bind={"x": x1, "p": self.arg["p"]})
        self.res: dict[str, Array] = {
            "x": x1,
            "f": np.zeros(1),
            "g": self._g.res["g"],
            "lam_x": np.zeros(n_x),
            "lam_g": np.zeros(n_g),
        }
        self._lam_x, self._lam_g = np.zeros(n_x), np.zeros(n_g)  # the QP's
        self._solver: Any = None
        self._stats: dict[str, Any] = {}

    def _problem(self) -> dict[str, Any]:
        r = self._data.res
        x0 = self.arg["x0"]

        def csc(k: str) -> sp.csc_matrix:
            indices, indptr, shape = self._sp[k]
            return sp.csc_matrix((r[k], indices, indptr), shape=shape)

        return {
            "P": csc("P"),
            "c": r["c"],
            "A": csc("A"),
            "b": -r["g"][self._dyn],
            "G": csc("G"),
            "h_l": self._lbg_obs - r["g"][self._obs],
            "x_l": self._lbx - x0,
            "x_u": self._ubx - x0,
        }

    def __call__(self) -> None:
        self._data()
        qp = self._problem()
        if self._solver is None:  # the sparsity is fixed: set up once, then update
            self._solver = piqp.SparseSolver()
            opts = self._solver.settings
            opts.max_iter = MAX_ITER
            # tighter than PIQP's defaults: the QPs are badly scaled (weights 1e-6 to
            # 1e5), and at the default relative tolerances a weakly active row can keep
            # both its multiplier and a gap of 0.1 mm, which the QP test rejects
            opts.eps_abs = opts.eps_duality_gap_abs = 1e-10
            opts.eps_rel = opts.eps_duality_gap_rel = 1e-12
            self._solver.setup(**qp, h_u=np.full(len(self._obs), np.inf))
        else:
            self._solver.update(**qp)
        status = self._solver.solve()
        out = self._solver.result
        solved = piqp_status(status) is QpStatus.SOLVED
        x1 = self.arg["x0"] + out.x
        # PIQP: P d + c + A'y + G'(z_u - z_l) + (z_bu - z_bl) = 0; CasADi: lam_g, lam_x.
        # An interior point leaves small multipliers on inactive rows, and the next
        # step's qrqp reads every nonzero one as active (a wrong start that cost it
        # hundreds of iterations); a row counts as active where its multiplier exceeds
        # its distance to the bound (the usual identification at an interior point)
        lam_g, lam_x = self._lam_g, self._lam_x
        lam_g[self._dyn] = out.y
        gap = qp["G"] @ out.x - qp["h_l"]
        lam_g[self._obs] = np.where(out.z_l > gap, -out.z_l, 0.0)
        gap_lo, gap_hi = x1 - self._lbx, self._ubx - x1
        lam_x[:] = np.where(out.z_bu > gap_hi, out.z_bu, 0.0) - np.where(
            out.z_bl > gap_lo, out.z_bl, 0.0
        )
        self._backtrack(out.x)
        # reported as sqpmethod reports a real-time step that took its one iteration
        self._stats = {
            "success": False,
            "return_status": "Maximum_Iterations_Exceeded" if solved else "QP_Failed",
            "iter_count": 1,
            "qp_iterations": int(out.info.iter),
        }

    def _backtrack(self, d: Array) -> None:
        """x1 = x0 + t d, the multipliers blended alike, with the longest t in 1, 1/2,
        ... 1/8 whose node 1 keeps its dynamics to `feas_tol`: a long full step leaves a
        defect there (the model is nonlinear), which `Nmpc._accepted` rejects; sqpmethod
        backtracks likewise, on its merit function."""
        res, x0 = self.res, self.arg["x0"]
        for t in BACKTRACK:
            res["x"][:] = x0 + t * d
            self._g()
            if np.max(np.abs(res["g"][self._dyn0]), initial=0.0) <= self._feas_tol:
                break
        res["lam_g"][:] = self.arg["lam_g0"] + t * (self._lam_g - self.arg["lam_g0"])
        res["lam_x"][:] = self.arg["lam_x0"] + t * (self._lam_x - self.arg["lam_x0"])

    def stats(self) -> dict[str, Any]:
        return self._stats
