"""`lm_net` and `lm_net_paper`: the seed paper's operation network trained online.

At every control step the network of eq. (3) (`network`), fed with the state
q = [theta = theta1 + phi, theta2, theta3, xB, yB], is trained for a few iterations so
that its output x3 approaches the reference r(t + dt); the trained weights then scale
the inputs into the next reference state (eq. 25), which the low-level controllers of
Fig. 4 turn into commands u = [v, omega, theta1_dot, theta2_dot, theta3_dot] for the
shared plant.

`lm_net` (rule = "corrected") is the rule of docs/paper_errata.md:
- eps3 = dE/dx3 = 2 (x3 - r) (+ the obstacle term), the sign of (12) fixed;
- diagonal Levenberg-Marquardt w_k <- w_k - (J_k^T e) / ((J^T J)_kk + mu) with the
  full-chain (J^T J)_kk (or, with `full`, the 5 x 5 step (J^T J + mu I)^-1 J^T e);
- mu decreased on improvement, increased and the step rejected otherwise, mu >= mu0;
- weights reset to 1 after every transfer;
- obstacle cost alpha (exp(-beta d) - exp(-beta R_d)) inside the detection sphere
  R_d = R_o + R_E: shifted so it does not jump where the sphere is entered.
Three additions the paper does not have, each because the rule above failed without it
(docs/methods/lm_net.md has the figures):
- the obstacle term enters the LM step by its first-order model, switched where the
  step crosses the sphere (`learning.LmRule._obstacle_step`): Gauss-Newton alone never
  sees an obstacle from outside, and every step into the sphere was rejected until the
  tracking error dragged the end-effector through it;
- each step is scaled to what the plant can do in one period
  (`control.ReachLimit.limit`), so the reference the step is judged at is one the robot
  can reach;
- a deterministic tie-break round an obstacle dead on the path (`objective.TieBreak`).

`lm_net_paper` (rule = "paper") is the learning rule exactly as printed, and it fails:
- eps3 = 2 (r - x3) (6) and eps12 = -eps22 l2 - ... (12) make every update of (17)-(23)
  a step *up* the error (gradient ascent);
- (23) divides by the local j^2 + mu of (24) instead of the full-chain (J^T J)_kk, and
  its numerator j eps is twice the LM one;
- mu is increased when the error improved and decreased otherwise (section 6), with no
  step rejection and no floor, so the ascent speeds up as it goes;
- the weights are kept from one step to the next (compounding, eq. 25 read literally);
- the obstacle cost (26)-(28) is unshifted.
On the paper's own line the first step's training multiplies E_p by 1e5 and throws
theta2 out of the network's domain; the run ends as `diverged` at step 0 (a reference
that leaves the domain while the training raised E_p is the rule's divergence, and a
non-finite network is one too).

Domain: the network is the kinematics of the paper's robot only (three revolute arm
joints, a vertical one then two horizontal ones, the mount B ahead of the axle) and its
arccos folding equals the kinematics only for theta, theta2 in (0, pi).  Another robot,
or a state or reference outside that domain, ends the run with `OutOfDomain`.
The geometry (d, l1, l2, l3) is read from the robot's Pinocchio model and the network's
output is checked against `robot.ee_position` at reset.

The package, one concept a module:
- `network`: the operation network of eq. (3) and its backward pass;
- `geometry`: the paper robot's geometry, its state as network inputs, the domain guard;
- `frame`: the step's local frame (`frame = "local"`);
- `objective`: E_p of (28), its output error signals, the obstacles, the tie-break;
- `learning`: the LM rule (trial steps, acceptance, mu), corrected and printed;
- `control`: Fig. 4's low-level controllers and the plant's reach in one period;
- `settings`: `LmNetSettings`;
- `method`: `LmNet`, the Method composing them.
"""

from mmbench.methods.lm_net.geometry import (
    DOMAIN_MARGIN,
    GEOMETRY_TOL,
    Geometry,
    check_domain,
    domain_violation,
    network_inputs,
    paper_geometry,
)
from mmbench.methods.lm_net.method import LmNet
from mmbench.methods.lm_net.network import ONES, Inputs, Nodes, OperationNet, Weights
from mmbench.methods.lm_net.settings import FRAMES, NET_INPUTS, RULES, LmNetSettings

__all__ = [
    "DOMAIN_MARGIN",
    "FRAMES",
    "GEOMETRY_TOL",
    "NET_INPUTS",
    "ONES",
    "RULES",
    "Geometry",
    "Inputs",
    "LmNet",
    "LmNetSettings",
    "Nodes",
    "OperationNet",
    "Weights",
    "check_domain",
    "domain_violation",
    "network_inputs",
    "paper_geometry",
]
