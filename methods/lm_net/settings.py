"""The settings of `lm_net` / `lm_net_paper`: one frozen dataclass, validated once.

The field names and defaults are part of every row's `settings` JSON and its run_id.
"""

from __future__ import annotations

from dataclasses import dataclass

from mmbench.methods.base import Settings

__all__ = ["FRAMES", "NET_INPUTS", "RULES", "LmNetSettings"]

RULES = ("corrected", "paper")
NET_INPUTS = ("reference", "measured")
FRAMES = ("world", "local")
MAX_ITERATIONS = 1000


@dataclass(frozen=True)
class LmNetSettings(Settings):
    """Settings of `lm_net` / `lm_net_paper`.

    Attributes:
        rule: "corrected" (docs/paper_errata.md) or "paper" (the printed equations).
        iterations: Training iterations per control step, 1 to 1000 (each is a network
            evaluation and an LM step; more would only hang the run).
        full: Take the 5 x 5 LM step instead of the diagonal one (corrected rule only).
        mu0: Initial LM damping, and its floor in the corrected rule.
        mu_inc: Damping factor on a failed iteration (corrected); on an improved one (paper).
        mu_dec: Damping factor on an improved iteration (corrected); on a failed one (paper).
        alpha: Weight of the obstacle cost inside the detection sphere.
        beta: Shape of the obstacle cost [1/m]; 0 means 1/R_o of each obstacle.
        net_input: "reference": the network's input is its own previous reference state
            (eq. 5, the paper's recursion); "measured": the measured state.
        base_kp: Feedback gain [1/s] of the base's B-point controller, capped at 1/dt.
        arm_kp: Feedback gain [1/s] of the arm's joint controllers, capped at 1/dt.
            (The feed-forward already takes the robot onto the reference when it is
            followed; the feedback only corrects what the plant did not do, and a
            deadbeat 1/dt would pass measurement noise at full gain.)
        exact_base: Invert the plant's exact arc for the base command, so B lands on its
            reference; otherwise the first-order off-axle point law alone.
        v_around: Corrected rule: least tangential speed [m/s] round an obstacle whose
            detection sphere holds the end-effector while the reference pulls it inwards
            (the deterministic tie-break of the symmetric case; 0 turns it off).
        reach_limit: Corrected rule: scale each LM step so the reference moves no further
            in one control step than the plant's rate limits allow (the step is then
            judged, accepted or rejected, at a reference the robot can reach).
        reanchor: With net_input = "reference": restart the recursion from the measured
            state when the robot is more than this many periods of full-rate motion away
            from the reference (0: never).
        frame: "world": the network in the world frame, as in the paper (theta must stay
            in (0, pi)); "local": in a frame turned and shifted at every step so that
            theta = pi/2 and B = (frame_offset, frame_offset) (see `frame.LocalFrame`).
        frame_offset: B's coordinates [m] in the local frame (the authority of b1, b2).
        codegen: Corrected rule: run the steps with no obstacle in reach as one compiled
            call (`lm_net.compiled`; false, or no C compiler: CasADi's virtual machine,
            the same values).
    """

    rule: str = "corrected"
    iterations: int = 5
    full: bool = False
    mu0: float = 0.05
    mu_inc: float = 1.05
    mu_dec: float = 0.95
    alpha: float = 1.0
    beta: float = 0.0
    net_input: str = "reference"
    base_kp: float = 10.0
    arm_kp: float = 10.0
    exact_base: bool = True
    v_around: float = 0.3
    reach_limit: bool = True
    reanchor: float = 10.0
    frame: str = "world"
    frame_offset: float = 1.0
    codegen: bool = True

    def __post_init__(self) -> None:
        if self.rule not in RULES:
            raise ValueError(f"rule = {self.rule!r}: allowed: {', '.join(RULES)}")
        if self.net_input not in NET_INPUTS:
            raise ValueError(f"net_input = {self.net_input!r}: allowed: {', '.join(NET_INPUTS)}")
        if self.frame not in FRAMES:
            raise ValueError(f"frame = {self.frame!r}: allowed: {', '.join(FRAMES)}")
        if self.reanchor < 0:
            raise ValueError(f"reanchor = {self.reanchor} must be >= 0")
        if self.frame_offset <= 0:
            raise ValueError(f"frame_offset = {self.frame_offset} must be > 0")
        if not 1 <= self.iterations <= MAX_ITERATIONS:
            raise ValueError(f"iterations = {self.iterations} must be in [1, {MAX_ITERATIONS}]")
        if self.full and self.rule == "paper":
            raise ValueError("full = true is a corrected-rule option (the paper has no 5 x 5 step)")
        if self.mu0 <= 0:
            raise ValueError(f"mu0 = {self.mu0} must be > 0")
        if self.mu_inc <= 0 or self.mu_dec <= 0:
            raise ValueError("mu_inc and mu_dec must be > 0")
        if self.rule == "corrected" and not (self.mu_inc >= 1.0 >= self.mu_dec):
            raise ValueError("corrected rule: need mu_inc >= 1 >= mu_dec")
        if self.alpha < 0 or self.beta < 0 or self.v_around < 0:
            raise ValueError("alpha, beta and v_around must be >= 0")
        if self.base_kp < 0 or self.arm_kp < 0:
            raise ValueError("base_kp and arm_kp must be >= 0")

    @property
    def paper(self) -> bool:
        """Whether this is the printed rule (`lm_net_paper`)."""
        return self.rule == "paper"
