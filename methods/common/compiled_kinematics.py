"""A method's per-step kinematic data as one CasADi function, compiled to C when it can be.

The Python hot path of a differential-IK step is dozens of small numpy operations
(~0.3-1 us each) around one Pinocchio call; here the whole of it is one expression graph:
the end-effector position p, its Jacobian J with respect to the plant's input u, and
whatever a method derives from them, evaluated by one call into compiled code through
buffers bound once (`BufferedCall`).  The kinematics are `casadi_kinematics`, generated
from the robot's Pinocchio model and tested against Pinocchio's own.

`input_jacobian(robot, s)` maps the state s = [x, y, phi, arm...] to (p, J): Pinocchio's
planar root has velocity (vx, vy, wz) in the base frame, so sdot = B(s) v with
B = blockdiag(R(phi), 1, I); the columns of B that the input drives (`robot.u_cols`) give
J = dp/ds B[:, u_cols].

`compile_or_interpret` compiles a list of functions into one cached library
(`common.codegen`) when asked and a C compiler exists, else keeps CasADi's virtual machine
with a one-line note: the same values either way.
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca

from mmbench.methods.common import codegen
from mmbench.methods.common.buffered_call import BufferedCall
from mmbench.methods.common.casadi_kinematics import frame_position, q_from_state
from mmbench.methods.common.codegen import Codegen, CompileError, note_once
from mmbench.robots.model import Robot

__all__ = [
    "BufferedCall",
    "StepCall",
    "all_far",
    "compile_or_interpret",
    "input_jacobian",
    "obstacle_symbols",
    "step_symbols",
]


def input_jacobian(robot: Robot, s: ca.SX) -> tuple[ca.SX, ca.SX]:
    """End-effector position p (3x1) [m] and its Jacobian (3 x nu) w.r.t. the input u."""
    p = frame_position(robot.model, robot.ee_frame_id, q_from_state(robot, s))
    c, sn = ca.cos(s[2]), ca.sin(s[2])
    n_arm = robot.n_arm
    B = ca.SX.zeros(robot.n_state, 3 + n_arm)  # Pinocchio's v -> sdot
    B[0, 0], B[0, 1], B[1, 0], B[1, 1], B[2, 2] = c, -sn, sn, c, 1.0
    for i in range(n_arm):
        B[3 + i, 3 + i] = 1.0
    cols = [int(c) for c in robot.u_cols]
    return p, ca.jacobian(p, s) @ B[:, cols]


def step_symbols(robot: Robot) -> tuple[ca.SX, ca.SX, ca.SX]:
    """The inputs of a step function: the state s, the reference p_ref [m] and its
    secant ff [m/s] over the next period."""
    return ca.SX.sym("s", robot.n_state), ca.SX.sym("p_ref", 3), ca.SX.sym("ff", 3)


def obstacle_symbols(m: int) -> tuple[ca.SX, ca.SX]:
    """The obstacle inputs of a step function: `c`, the m centres [m] one after another
    (an (m, 3) C-ordered array's memory), and `r`, the distance [m] within which each
    obstacle needs the method's attention."""
    return ca.SX.sym("c", 3 * m), ca.SX.sym("r", m)


def all_far(p: ca.SX, c: ca.SX, r: ca.SX) -> ca.SX:
    """1 when no obstacle needs attention: each end-effector-centre distance d is at
    least its r, or below 1e-9 (the centre itself, where no direction exists; the
    methods skip that obstacle too).  The methods' own loops, in Python, then have
    nothing to do."""
    far = ca.SX(1)
    for o in range(r.numel()):
        diff = p - c[3 * o : 3 * o + 3]
        d = ca.sqrt(ca.dot(diff, diff))
        far = ca.logic_and(far, ca.logic_or(d >= r[o], d < 1e-9))
    return far


class StepCall:
    """A step function (s, p_ref, ff) -> named outputs, compiled when it can be (the
    library is named after the function), called through buffers bound once: after
    `eval`, `out[name]` holds each output, overwritten by the next call (`into`: outputs
    written straight into the caller's arrays; `bind`: further inputs read from the
    caller's arrays, e.g. the obstacle centres, which it updates in place)."""

    def __init__(
        self,
        who: str,
        f: ca.Function,
        codegen: bool,
        into: dict | None = None,
        bind: dict | None = None,
    ) -> None:
        self.codegen: Codegen | None
        (f,), self.codegen = compile_or_interpret(who, f.name(), [f], codegen)
        call = BufferedCall(f, into=into, bind=bind)
        self._s, self._p_ref, self._ff = call.arg["s"], call.arg["p_ref"], call.arg["ff"]
        self.out = call.res
        self._eval = call.__call__

    def eval(self, s, p_ref, ff) -> None:
        self._s[:] = s
        self._p_ref[:] = p_ref
        self._ff[:] = ff
        self._eval()


def compile_or_interpret(
    who: str, name: str, functions: Sequence[ca.Function], enabled: bool
) -> tuple[list[ca.Function], Codegen | None]:
    """`functions` compiled into the cached library `name` (with the `Codegen` that did
    it), or as they are when `enabled` is false, no C compiler exists or it fails (then
    one note on stderr names `who` and why)."""
    if not enabled:
        return list(functions), None
    if codegen.compiler() is None:
        note_once(
            f"{who}: no C compiler found (set CC or install gcc): its step functions "
            "run in CasADi's virtual machine, slower"
        )
        return list(functions), None
    cg = Codegen()
    try:
        return cg.compile_functions(name, functions), cg
    except CompileError as exc:
        note_once(f"{who}: {exc}; running CasADi's virtual machine instead")
        return list(functions), None
