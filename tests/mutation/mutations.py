"""The mutations: deliberate bugs in the real source, each with the tests that must catch it.

Each `old` is text that occurs exactly once in its file (the engine refuses it otherwise,
so an edit of the source that moves the text makes the check fail, not pass).  The tests
are the few that should notice, not the whole suite: a mutation that only the whole suite
catches is a sign that no test is about that behaviour.
"""

from __future__ import annotations

from tests.mutation.engine import Mutation

BASELINE = "tests/contract/test_baselines.py::test_method_meets_its_baseline"
PLANT = "tests/unit/run/test_plant.py"
TIMING = "tests/unit/run/test_timing_window.py"
TARGETS = "tests/contract/test_mutation_targets.py"
PINV = "tests/unit/methods/test_pinv_nullspace.py"
QP = "tests/unit/methods/test_qp_ik.py"
LM = "tests/unit/methods/test_lm_net.py"
# the compiled loop against the Python one: a change to either breaks their equality
LM_LOOPS = "tests/unit/methods/test_compiled_kinematics.py::test_lm_net_compiled_loop_gives_the_python_loops_rows"
NMPC = "tests/unit/methods/test_nmpc.py"
RTI = "tests/unit/methods/test_nmpc_rti.py"
PINK = "tests/unit/methods/test_pink_ik.py"
MISMATCH = "tests/unit/run/test_plant_mismatch.py"
MOVING = "tests/unit/scenario/test_moving_obstacles.py"
DAMAGED = "tests/unit/store/test_damaged_results.py"
# the compiled common steps against their own formulas (not against the Python path)
PINV_STEP = "tests/unit/methods/test_compiled_steps.py::test_the_compiled_pinv_step_is_its_formula"
QP_STEP = "tests/unit/methods/test_compiled_steps.py::test_the_compiled_qp_ik_step_is_its_formula"


def baseline(method: str, *scenarios: str) -> tuple[str, ...]:
    """Node ids of the baseline test for `method` on `scenarios`."""
    return tuple(f"{BASELINE}[{method}-{sc}]" for sc in scenarios)


MUTATIONS: tuple[Mutation, ...] = (
    # --- the plant: integration -----------------------------------------------------
    Mutation(
        "plant_euler_chord",
        "robots/kinematics.py",
        "chord = v * dt * (_sinc(half / math.pi))",
        "chord = v * dt",
        (f"{PLANT}::test_exact_arc_matches_fine_rk4",),
        "the base moves by the Euler chord v dt instead of the arc's v dt sinc(omega dt / 2)",
    ),
    Mutation(
        "plant_heading_at_start",
        "robots/kinematics.py",
        "chord = v * dt * (_sinc(half / math.pi))\n    mid = phi + half",
        "chord = v * dt * (_sinc(half / math.pi))\n    mid = phi",
        (
            f"{PLANT}::test_exact_arc_matches_fine_rk4",
            f"{PLANT}::test_plant_base_step_is_the_no_slip_unicycle_integrated_independently",
        ),
        "the chord is taken along the start heading instead of the mid-arc heading",
    ),
    # --- the plant: saturation and clamping -----------------------------------------
    Mutation(
        "plant_no_input_clip",
        "bench/run/plant.py",
        "u_sat, input_saturated = self.u_box.clip(u)",
        "u_sat, input_saturated = list(u), self.u_box.unmoved",
        (f"{PLANT}::test_saturation_and_clamping_are_counted",),
        "inputs are not clipped to the robot's rate limits",
    ),
    Mutation(
        "plant_arm_unsaturated_rate",
        "bench/run/plant.py",
        "return arm_advance(s, base, u_sat, input_saturated",
        "return arm_advance(s, base, list(u), input_saturated",
        (f"{PLANT}::test_a_saturated_step_integrates_the_applied_input_not_the_command",),
        "the arm integrates the commanded rate u[2:] instead of the saturated u_sat[2:]",
    ),
    Mutation(
        "plant_no_joint_clamp",
        "bench/run/plant.py",
        "arm_c, joint_clamped = q_box.clip(arm)",
        "arm_c, joint_clamped = arm, q_box.unmoved",
        (f"{PLANT}::test_saturation_and_clamping_are_counted",),
        "arm positions are not clamped to the joint limits",
    ),
    Mutation(
        "plant_clamp_keeps_rate",
        "bench/run/plant.py",
        "u_sat = u_sat[:nb] + [(c - qi) / dt for c, qi in zip(arm_c, q, strict=True)]",
        "u_sat = u_sat[:nb] + u_sat[nb:]",
        (f"{TARGETS}::test_a_clamped_joint_reports_the_rate_it_actually_moved",),
        "after a joint clamp the applied rate is not recomputed (records motion that did not happen)",
    ),
    # --- the holonomic base (robot files, issue 14) ----------------------------------
    Mutation(
        "plant_omni_euler_chord",
        "robots/kinematics.py",
        "k = dt * _sinc(half / math.pi)",
        "k = dt",
        ("tests/unit/robots/test_robot_files.py::test_omni_arc_against_a_hand_computation",),
        "the omnidirectional base moves by the Euler step instead of the arc's chord",
    ),
    Mutation(
        "plant_omni_vy_sign",
        "robots/kinematics.py",
        "y + k * (s * vx + c * vy)",
        "y + k * (s * vx - c * vy)",
        (
            "tests/unit/robots/test_robot_files.py::test_omni_arc_is_the_integral_of_the_body_velocity",
        ),
        "the sideways velocity's world y component has the wrong sign",
    ),
    Mutation(
        "model_holonomic_vx_vy_swapped",
        "robots/model.py",
        'base_cols = [0, 1, 2] if spec.base == "holonomic"',
        'base_cols = [1, 0, 2] if spec.base == "holonomic"',
        ("-k test_input_jacobian_matches_finite_differences_through_the_plant",),
        "the holonomic input Jacobian takes vy's column for vx and vx's for vy",
    ),
    Mutation(
        "pink_holonomic_keeps_no_sideways",
        "methods/pink_ik.py",
        'if lim.base == "diff_drive":\n            self.limits.append(NoSidewaysLimit(model))',
        "self.limits.append(NoSidewaysLimit(model))",
        (
            "tests/unit/robots/test_robot_files.py::test_the_holonomic_robot_tracks_the_paper_line_moving_sideways[pink_ik]",
        ),
        "pink_ik forbids a holonomic base's sideways motion",
    ),
    # --- metrics: the error's time index ----------------------------------------------
    Mutation(
        "trace_error_at_previous_reference",
        "bench/run/record.py",
        "self._reference = sc.reference.position(t)",
        "self._reference = sc.reference.position(np.maximum(t - sc.dt, 0.0))",
        ("tests/unit/run/test_runner.py::test_metrics_follow_design_definitions",),
        "row k+1's error is against the reference at k dt instead of (k+1) dt",
    ),
    Mutation(
        "runner_divergence_at_previous_reference",
        "bench/run/single.py",
        "r = R[k + 1]  # the trace's error_m",
        "r = R[k]  # the trace's error_m",
        (f"{TARGETS}::test_the_divergence_check_uses_the_reference_after_the_step",),
        "the divergence check compares the state after step k with the reference at k dt",
    ),
    Mutation(
        "metrics_tail_is_the_first_80_percent",
        "bench/run/metrics.py",
        "tail = e[int(np.floor((1 - TAIL_FRACTION) * e.size)) :]",
        "tail = e[int(np.floor(TAIL_FRACTION * e.size)) :]",
        (f"{TARGETS}::test_error_metrics_on_a_known_error_sequence",),
        "the tail error is the max over the last 80 % of the steps instead of the last 20 %",
    ),
    # --- metrics: clearance -----------------------------------------------------------
    Mutation(
        "clearance_minus_ee_radius",
        "bench/run/metrics.py",
        "axis=1) - o.radius for o in scenario.obstacles]",
        "axis=1) - scenario.ee_radius for o in scenario.obstacles]",
        ("tests/unit/run/test_runner.py::test_metrics_follow_design_definitions",),
        "clearance subtracts the end-effector radius R_E instead of the obstacle radius R_o",
    ),
    Mutation(
        "clearance_farthest_obstacle",
        "bench/run/metrics.py",
        "return np.min(np.vstack(d), axis=0)",
        "return np.max(np.vstack(d), axis=0)",
        (f"{TARGETS}::test_clearance_is_to_the_nearest_of_several_obstacles",),
        "the per-step clearance is to the farthest obstacle instead of the nearest",
    ),
    Mutation(
        "clearance_max_over_steps",
        "bench/run/metrics.py",
        "float(np.nanmin(d)) if scenario.obstacles",
        "float(np.nanmax(d)) if scenario.obstacles",
        ("tests/unit/run/test_runner.py::test_metrics_follow_design_definitions",),
        "min_obstacle_distance_m is the max over the steps instead of the min",
    ),
    # --- metrics: the timing window ---------------------------------------------------
    Mutation(
        "timing_window_holds_the_plant",
        "bench/run/single.py",
        "            cmd = method.step(obs)\n            T_NS[k + 1] = wall_ns() - a\n",
        "            cmd = method.step(obs)\n"
        "            advance(s, np.asarray(cmd.u, dtype=float).tolist(), dt)\n"
        "            T_NS[k + 1] = wall_ns() - a\n",
        (f"{TIMING}::test_a_slow_plant_is_not_in_the_step_time",),
        "the plant step is inside the timed window of method.step",
    ),
    Mutation(
        "timing_window_holds_the_kinematics",
        "bench/run/single.py",
        "            cmd = method.step(obs)\n            T_NS[k + 1] = wall_ns() - a\n",
        "            cmd = method.step(obs)\n"
        "            ee_position(s)\n"
        "            T_NS[k + 1] = wall_ns() - a\n",
        (f"{TIMING}::test_a_slow_forward_kinematics_is_not_in_the_step_time",),
        "forward kinematics is inside the timed window of method.step",
    ),
    Mutation(
        "timing_in_ms_not_us",
        "bench/run/record.py",
        "np.where(k > 0, T_NS / 1e3, np.nan)",
        "np.where(k > 0, T_NS / 1e6, np.nan)",
        (f"{TIMING}::test_a_slow_method_is_in_the_step_time",),
        "step times are recorded in ms under a column in us",
    ),
    Mutation(
        "timing_warmup_not_excluded",
        "bench/run/metrics.py",
        "us = np.asarray(step_time_us, dtype=float)[warmup:]",
        "us = np.asarray(step_time_us, dtype=float)",
        (f"{TARGETS}::test_timing_excludes_the_warm_up_steps",),
        "the warm-up steps' times are included in the step-time statistics",
    ),
    # --- the row and the run's status -------------------------------------------------
    Mutation(
        "method_claims_timeout",
        "bench/run/failures.py",
        'METHOD_STATUSES = ("diverged", "solver_failure", "error")',
        'METHOD_STATUSES = ("diverged", "solver_failure", "error", "timeout")',
        (
            "tests/unit/run/test_failures.py::test_timeout_ok_and_unknown_statuses_are_errors_with_the_message_kept[timeout]",
        ),
        "a method may end its run as `timeout`, the harness's verdict on the wall clock",
    ),
    Mutation(
        "row_names_a_trace_not_kept",
        "bench/run/row.py",
        '"trace": trace_file(run_id) if keeps_trace(context.traces, success) else "",',
        '"trace": trace_file(run_id),',
        (
            "tests/unit/store/test_results.py::test_the_row_is_whole_when_built_its_trace_named_only_if_the_policy_keeps_it",
        ),
        "a row names a trace file that its --traces policy does not keep",
    ),
    # --- pinv_nullspace ---------------------------------------------------------------
    Mutation(
        "pinv_obstacle_row_sign",
        "methods/pinv_nullspace.py",
        "Jo = np.vstack([near[i][0] @ J for i in active]) if active else None",
        "Jo = np.vstack([-(near[i][0] @ J) for i in active]) if active else None",
        (
            f"{PINV}::test_the_obstacle_task_has_priority_over_a_task_pushing_in",
            *baseline("pinv_nullspace", "two_obstacles"),
        ),
        "the obstacle row's sign is flipped (the priority task pulls the end-effector in)",
    ),
    Mutation(
        "damper_gain_doubled",
        "methods/common/obstacle_damper.py",
        "return -self.k * (d - d_s)",
        "return -2.0 * self.k * (d - d_s)",
        (
            f"{PINV}::test_the_obstacle_task_has_priority_over_a_task_pushing_in",
            f"{QP}::test_obstacle_rows_match_finite_differences_of_the_distance",
        ),
        "the shared damper's rate is twice k (d_s - d) (pinv_nullspace's and qp_ik's)",
    ),
    Mutation(
        "pinv_no_feedback",
        "methods/pinv_data.py",
        "xd = ff + (p_ref - p) * kp",
        "xd = ff + (p_ref - p) * 0.0",
        baseline("pinv_nullspace", "line", "line_noisy"),
        "the task velocity is feed-forward only (no proportional feedback)",
    ),
    Mutation(
        "pinv_tie_break_other_side",
        "methods/common/obstacle_damper.py",
        "sb = signed_side_direction(n, xt)",
        "sb = -signed_side_direction(n, xt)",
        (
            f"{TARGETS}::test_pinv_nullspace_goes_round_a_head_on_obstacle_on_the_z_cross_n_side",
            *baseline("pinv_nullspace", "obstacle_centered"),
        ),
        "pinv_nullspace's tie-break goes round on the -b side",
    ),
    Mutation(
        "pinv_tie_break_full_speed",
        "methods/common/obstacle_damper.py",
        "return xd + sb * (v_around - max(float(xt @ sb), 0.0))",
        "return xd + sb * v_around",
        (
            f"{TARGETS}::test_pinv_tie_break_tops_the_tangential_speed_up_to_v_around",
            *baseline("pinv_nullspace", "obstacle_centered"),
        ),
        "the tie-break adds v_around on top of the tangential speed already there",
    ),
    # --- qp_ik ------------------------------------------------------------------------
    Mutation(
        "qp_obstacle_row_sign",
        "methods/qp_ik/method.py",
        "row = n @ J",
        "row = -(n @ J)",
        (
            f"{QP}::test_obstacle_rows_match_finite_differences_of_the_distance",
            *baseline("qp_ik", "obstacle"),
        ),
        "the QP's obstacle row is -n^T J (the damper bounds the approach the wrong way)",
    ),
    Mutation(
        "qp_damper_at_influence_distance",
        "methods/qp_ik/method.py",
        "bound = damper.rate(d, self.d_s[o])",
        "bound = damper.rate(d, self.d_i[o])",
        (
            f"{QP}::test_obstacle_rows_match_finite_differences_of_the_distance",
            f"{QP}::test_safety_margin_is_never_entered_when_the_reference_pushes_through",
        ),
        "the damper bound is measured from the influence distance instead of the safety distance",
    ),
    Mutation(
        "qp_no_feedback",
        "methods/qp_ik/data.py",
        "xd = (p_ref - p) * kp + ff",
        "xd = (p_ref - p) * 0.0 + ff",
        (f"{QP}::test_tracking_rows_are_the_jacobian_and_the_slack",),
        "qp_ik's task velocity is feed-forward only (no proportional feedback)",
    ),
    Mutation(
        "qp_observer_sign",
        "methods/qp_ik/method.py",
        "bound += max(self.d_pred[o] - d, 0.0) / dt",
        "bound += max(d - self.d_pred[o], 0.0) / dt",
        (
            f"{QP}::test_the_observer_adds_last_steps_overestimate_and_never_asks_more_than_holding_still",
        ),
        "the disturbance observer corrects by the underestimate instead of the overestimate",
    ),
    Mutation(
        "qp_arm_lower_bound_ignores_joint_range",
        "methods/qp_ik/data.py",
        "arm_lo = ca.fmax(ca.DM(lim.u_lower[-robot.n_arm :]), ca.DM(lim.q_lower / dt) - q_dt)",
        "arm_lo = ca.DM(lim.u_lower[-robot.n_arm :]) + 0.0 * q_dt",
        (f"{TARGETS}::test_qp_ik_arm_rate_bounds_come_from_the_rate_limits_and_the_joint_range",),
        "the arm's lower rate bound ignores the joint range (only the rate limit)",
    ),
    Mutation(
        "qp_arm_upper_bound_ignores_joint_range",
        "methods/qp_ik/data.py",
        "arm_hi = ca.fmin(ca.DM(lim.u_upper[-robot.n_arm :]), ca.DM(lim.q_upper / dt) - q_dt)",
        "arm_hi = ca.DM(lim.u_upper[-robot.n_arm :]) + 0.0 * q_dt",
        (f"{TARGETS}::test_qp_ik_arm_rate_bounds_come_from_the_rate_limits_and_the_joint_range",),
        "the arm's upper rate bound ignores the joint range (only the rate limit)",
    ),
    Mutation(
        "qp_unconstrained_first_ignores_obstacle_rows",
        "methods/qp_ik/method.py",
        "return bool((self.A[rows, : self.nu] @ self.data.u_free >= self.l[rows]).all())",
        "return True",
        (
            f"{QP}::test_the_unconstrained_first_answer_is_the_solvers_and_the_solver_takes_the_rest",
        ),
        "qp_ik returns the unconstrained optimum even where it violates an obstacle row",
    ),
    Mutation(
        "qp_unconstrained_first_ignores_bounds",
        "methods/qp_ik/data.py",
        "inside = ca.mmin(ca.vertcat(u_free - lo, hi - u_free)) >= INSIDE_BY",
        "inside = ca.mmin(ca.vertcat(u_free - lo, hi - u_free)) >= -1e9",
        (
            f"{QP}::test_the_unconstrained_first_answer_is_the_solvers_and_the_solver_takes_the_rest",
        ),
        "qp_ik returns the unconstrained optimum even where it leaves the input bounds",
    ),
    Mutation(
        "far_ignores_the_obstacles",
        "methods/common/compiled_kinematics.py",
        "far = ca.logic_and(far, ca.logic_or(d >= r[o], d < 1e-9))",
        "far = ca.logic_and(far, ca.logic_or(d >= 0 * r[o], d < 1e-9))",
        (
            f"{QP}::test_safety_margin_is_never_entered_when_the_reference_pushes_through",
            f"{PINV}::test_keeps_the_safety_margin_at_both_control_periods",
        ),
        "the compiled step says every obstacle is far: qp_ik and pinv_nullspace skip them",
    ),
    Mutation(
        "qp_tie_break_other_side",
        "methods/common/obstacle_damper.py",
        "return signed_side_direction(n, xt) * (v_around - nt)",
        "return -signed_side_direction(n, xt) * (v_around - nt)",
        (f"{QP}::test_tie_break_is_deterministic_and_goes_round_on_the_z_cross_n_side",),
        "qp_ik's tie-break bias points to the -b side",
    ),
    # --- the shared tie-break geometry --------------------------------------------------
    Mutation(
        "tie_break_b_is_n_cross_z",
        "methods/common/obstacle_damper.py",
        "b = np.cross([0.0, 0.0, 1.0], n)",
        "b = np.cross(n, [0.0, 0.0, 1.0])",
        (
            f"{QP}::test_tie_break_is_deterministic_and_goes_round_on_the_z_cross_n_side",
            f"{TARGETS}::test_side_sign_of_a_head_on_approach_is_plus_b",
        ),
        "the shared side direction is n x e_z (right of n) instead of e_z x n",
    ),
    Mutation(
        "tie_break_xy_is_n_cross_z",
        "methods/common/obstacle_damper.py",
        "bx, by = -ny, nx",
        "bx, by = ny, -nx",
        (f"{TARGETS}::test_lm_net_tie_break_moves_a_head_on_target_to_the_z_cross_n_side",),
        "the float form of the side direction (lm_net's) points right of n",
    ),
    Mutation(
        "tie_break_head_on_goes_minus_b",
        "methods/common/obstacle_damper.py",
        "return -1.0 if along < -SIDE_TOL else 1.0",
        "return -1.0 if along < SIDE_TOL else 1.0",
        (
            f"{QP}::test_tie_break_is_deterministic_and_goes_round_on_the_z_cross_n_side",
            f"{TARGETS}::test_side_sign_of_a_head_on_approach_is_plus_b",
            f"{TARGETS}::test_lm_net_tie_break_moves_a_head_on_target_to_the_z_cross_n_side",
        ),
        "a head-on approach (no lean either way) goes round on -b instead of +b",
    ),
    # --- lm_net -----------------------------------------------------------------------
    Mutation(
        "lm_step_twice_gauss_newton",
        "methods/lm_net/learning.py",
        "d3, d4 = -0.5 * g[3] / (D[3] + mu), -0.5 * g[4] / (D[4] + mu)",
        "d3, d4 = -g[3] / (D[3] + mu), -g[4] / (D[4] + mu)",
        (
            LM_LOOPS,
            f"{LM}::test_corrected_diagonal_step_is_lm_with_the_full_chain_denominator",
        ),
        "the LM step of the base weights b1, b2 is twice the Gauss-Newton step",
    ),
    Mutation(
        "lm_accepts_every_step",
        "methods/lm_net/learning.py",
        "improved = E_new < E",
        "improved = math.isfinite(E_new)",
        (
            LM_LOOPS,
            f"{LM}::test_mu_rule_per_iteration",
        ),
        "the corrected rule accepts every finite trial step, better or worse",
    ),
    Mutation(
        "lm_accepts_against_the_start",
        "methods/lm_net/learning.py",
        "improved = E_new < E",
        "improved = E_new < E_start",
        (
            LM_LOOPS,
            f"{TARGETS}::test_lm_training_accepts_only_steps_that_improve_the_current_iterate",
        ),
        "a trial step is judged against E_p before the iterations, not the current iterate",
    ),
    Mutation(
        "lm_mu_without_floor",
        "methods/lm_net/learning.py",
        "self.mu = max(self.mu * st.mu_dec, st.mu0)",
        "self.mu = self.mu * st.mu_dec",
        (
            LM_LOOPS,
            f"{LM}::test_corrected_training_never_raises_E_p_and_keeps_mu_above_its_floor",
            f"{LM}::test_mu_rule_per_iteration[corrected-python]",
        ),
        "the corrected rule's damping mu falls below its floor mu0 on improvement",
    ),
    Mutation(
        "lm_reach_limit_off",
        "methods/lm_net/learning.py",
        "self._reach_limit = settings.reach_limit",
        "self._reach_limit = False",
        (
            LM_LOOPS,
            *baseline("lm_net", "line", "obstacle"),
        ),
        "lm_net's steps are not scaled into the plant's reach",
    ),
    Mutation(
        "lm_compiled_step_doubled",
        "methods/lm_net/compiled.py",
        "d = [-0.5 * g[k] / (D[k] + mu) for k in range(5)]",
        "d = [-1.0 * g[k] / (D[k] + mu) for k in range(5)]",
        (LM_LOOPS,),
        "the compiled loop's LM step is twice the Gauss-Newton step",
    ),
    Mutation(
        "lm_compiled_accepts_worse",
        "methods/lm_net/compiled.py",
        "better = E_new < E",
        "better = E_new > E",
        (LM_LOOPS,),
        "the compiled loop accepts only the trial steps that make E_p worse",
    ),
    Mutation(
        "lm_obstacle_numerator_doubled",
        "methods/lm_net/learning.py",
        "lam = (r_d - dist - sum(a[k] * delta[k] for k in range(5))) / aha",
        "lam = 2.0 * (r_d - dist - sum(a[k] * delta[k] for k in range(5))) / aha",
        (
            f"{LM}::test_obstacle_step_slides_on_the_detection_sphere_instead_of_entering_it",
            *baseline("lm_net", "obstacle_centered"),
        ),
        "the obstacle step's numerator is doubled (the step overshoots the sphere outwards)",
    ),
    # --- nmpc -------------------------------------------------------------------------
    Mutation(
        "nmpc_obstacle_radius_shrunk",
        "methods/nmpc/ocp.py",
        "return (ca.dot(d, d) - r_d**2) / (2.0 * r_d)",
        "return (ca.dot(d, d) - (0.9 * r_d) ** 2) / (2.0 * r_d)",
        (
            f"{NMPC}::test_obstacle_constraint_holds_at_every_node_of_the_returned_plans[nmpc_ms]",
            f"{RTI}::test_obstacle_rows_hold_at_every_node_of_the_returned_plans",
            *baseline("nmpc_ms", "obstacle"),
        ),
        "the obstacle row of nmpc_ms and nmpc keeps 0.9 R_d from the centre instead of R_d",
    ),
    Mutation(
        "rti_joint_rows_dropped",
        "methods/nmpc/condensed.py",
        "if finite.size and (k == N - 1 or block[k + 1] != block[k]):  # a block's end",
        "if False:",
        (f"{RTI}::test_joint_limits_hold_at_every_node_though_rows_are_at_block_ends_only",),
        "nmpc's plans have no joint-limit rows",
    ),
    Mutation(
        "rti_shift_ignores_the_period",
        "methods/nmpc/condensed.py",
        "mid = dt + 0.5 * (tau[first] + tau[last])",
        "mid = 0.5 * (tau[first] + tau[last])",
        (f"{RTI}::test_unblocked_shift_is_the_multiple_shooting_shift",),
        "nmpc's warm start is the previous plan unshifted",
    ),
    Mutation(
        "rti_no_trust_region",
        "methods/nmpc/condensed.py",
        "if fraction > 0 and count > 0:",
        "if False:",
        (f"{RTI}::test_obstacle_rows_hold_at_every_node_of_the_returned_plans",),
        "nmpc's blocks move without trust regions (the far nodes' rollout enters the obstacle)",
    ),
    Mutation(
        "nmpc_piqp_bound_multipliers_flipped",
        "methods/nmpc/piqp_step.py",
        "lam_x[:] = np.where(out.z_bu > gap_hi, out.z_bu, 0.0) - np.where(",
        "lam_x[:] = -np.where(out.z_bu > gap_hi, out.z_bu, 0.0) + np.where(",
        (f"{NMPC}::test_the_piqp_retry_is_the_qp_solution_with_multipliers_that_pass_the_qp_test",),
        "the PIQP retry maps its bound multipliers to CasADi's with the wrong sign",
    ),
    Mutation(
        "nmpc_piqp_first_never_ends",
        "methods/nmpc/method.py",
        "self._piqp_first -= 1",
        "self._piqp_first -= 0",
        (f"{NMPC}::test_after_a_step_qrqp_failed_on_the_next_steps_start_with_piqp",),
        "once PIQP has rescued a step, qrqp never goes first again",
    ),
    Mutation(
        "nmpc_limit_repulsion_off",
        "methods/nmpc/ocp.py",
        "    return pen * pen\n",
        "    return pen * 0.0\n",
        (
            f"{NMPC}::test_the_limit_repulsion_is_zero_inside_the_band_edges_and_counts_in_band_units",
        ),
        "the nmpc family's joint-limit repulsion is zero everywhere",
    ),
    Mutation(
        "nmpc_qp_check_ignores_the_bounds",
        "methods/nmpc/qp_check.py",
        "parts += [cast(ca.SX, lbx[lo] - x_q[lo]), x_q[hi] - ubx[hi]]",
        "parts += []",
        (f"{NMPC}::test_wrong_qp_steps_are_retried_not_accepted",),
        "the QP test no longer checks that the QP's solution is within the bounds",
    ),
    Mutation(
        "nmpc_slack_tightens",
        "methods/nmpc/ocp.py",
        "+ dec.SL[k][o])",
        "- dec.SL[k][o])",
        (f"{NMPC}::test_slack_is_used_only_when_the_start_is_inside_the_margin[nmpc_ms]",),
        "the obstacle slack tightens the constraint instead of relaxing it",
    ),
    Mutation(
        "nmpc_warm_start_unshifted",
        "methods/nmpc/method.py",
        "U = self._x[ocp.iu][self._jmap]",
        "U = self._x[ocp.iu]",
        (f"{NMPC}::test_failed_solves_fall_back_to_the_shifted_plan_then_end_the_run[nmpc_ms]",),
        "the warm start (and the fallback) reuses the last plan without shifting it",
    ),
    Mutation(
        "nmpc_no_obstacle_prediction",
        "methods/nmpc/ocp.py",
        "return par.obs[:3, o] + t * par.obs[3:6, o], par.obs[6, o]",
        "return par.obs[:3, o], par.obs[6, o]",
        (
            "tests/unit/methods/test_nmpc_prediction.py::test_a_node_sees_the_obstacle_where_its_velocity_takes_it",
            "tests/unit/methods/test_nmpc_prediction.py::test_the_margin_is_kept_against_a_moving_sphere[obstacle_crossing-nmpc]",
        ),
        "every node of the horizon sees an obstacle where it is now (no prediction of its motion)",
    ),
    Mutation(
        "delay_not_predicted",
        "methods/common/delay.py",
        "return Observation(obs.k, obs.t + self.steps * self.dt, self.predict(obs.state))",
        "return obs",
        (
            "tests/unit/methods/test_delay.py::test_the_prediction_is_the_plant_over_the_commands_in_flight",
            "tests/unit/methods/test_delay.py::test_told_the_plant_s_delay_a_method_tracks_and_keeps_its_margin[line_delay-nmpc]",
        ),
        "a method told its delay plans from the measured state, not from where its commands in flight lead",
    ),
    Mutation(
        "nmpc_shift_map_by_nothing",
        "methods/nmpc/shift.py",
        "mid = dt + 0.5 * (tau[:-1] + tau[1:])",
        "mid = 0.5 * (tau[:-1] + tau[1:])",
        (f"{NMPC}::test_shift_map_on_the_default_grid",),
        "the shift map does not move the plan by one control period",
    ),
    Mutation(
        "nmpc_fallback_always_shifted",
        "methods/nmpc/method.py",
        "return inputs[int(np.argmin(depths))]",
        "return inputs[0]",
        (
            "tests/unit/methods/test_nmpc_prediction.py::test_a_fallback_next_to_a_sphere_takes_the_input_that_stays_out",
        ),
        "a rejected nmpc_ms step applies the shifted plan even when it leads into a margin",
    ),
    Mutation(
        "pool_dead_worker_taken_for_alive",
        "bench/run/executors/pool.py",
        "        if w.process.is_alive():\n            if limit is None",
        "        if True:\n            if limit is None",
        (
            "tests/system/test_isolation.py::test_a_run_that_takes_its_worker_down_is_a_row_and_the_campaign_goes_on[segfault-crashed-its worker process was killed by SIGSEGV during the run]",
        ),
        "a worker that died in a run is waited on as if it were still making it",
    ),
    # --- pink_ik ----------------------------------------------------------------------
    Mutation(
        "pink_barriers_off",
        "methods/pink_ik.py",
        "        if st.obstacles:\n",
        "        if not st.obstacles:\n",
        (
            f"{PINK}::test_pinks_spherical_barrier_keeps_the_margin_and_without_it_the_margin_is_entered",
        ),
        "pink_ik adds its obstacle barriers only when asked not to",
    ),
    Mutation(
        "pink_barrier_ignores_obstacle_velocity",
        "methods/pink_ik.py",
        "gain_function(value) - 2.0 * float(d @ self.velocity)",
        "gain_function(value)",
        (
            f"{PINK}::test_the_moving_sphere_barrier_keeps_the_margin_where_pinks_stock_one_does_not",
        ),
        "pink_ik's barrier takes every obstacle for standing still",
    ),
    Mutation(
        "pink_barrier_at_obstacle_radius",
        "methods/pink_ik.py",
        "frames.append((name, o.detection_radius))",
        "frames.append((name, o.radius))",
        (
            f"{PINK}::test_pinks_spherical_barrier_keeps_the_margin_and_without_it_the_margin_is_entered",
            *baseline("pink_ik", "obstacle"),
        ),
        "pink_ik's barrier radius is R_o instead of R_o + R_E",
    ),
    # --- the [plant] table and moving obstacles ------------------------------------------
    Mutation(
        "plant_delay_one_period_short",
        "bench/run/plant_mismatch.py",
        "deque([0.0] * nu for _ in range(mismatch.delay_steps))",
        "deque([0.0] * nu for _ in range(mismatch.delay_steps - 1))",
        (f"{MISMATCH}::test_a_delay_of_two_steps_acts_the_command_two_periods_late",),
        "a command acts delay_steps - 1 periods late",
    ),
    Mutation(
        "plant_scale_before_saturation",
        "bench/run/plant_mismatch.py",
        "vx, vy0, omega = u_sat[0], 0.0, u_sat[1]",
        "vx, vy0, omega = u_act[0], 0.0, u_act[1]",
        (f"{MISMATCH}::test_the_speed_scales_act_on_the_saturated_command",),
        "the speed scales act on the unsaturated command (the limits are bypassed)",
    ),
    Mutation(
        "plant_slip_forward_not_sideways",
        "bench/run/plant_mismatch.py",
        "pose = omni_pose(pose[0], pose[1], pose[2], vx, vy0 + slip, omega, h)",
        "pose = omni_pose(pose[0], pose[1], pose[2], vx + slip, vy0, omega, h)",
        (f"{MISMATCH}::test_slip_is_a_seeded_sideways_velocity_drawn_per_substep",),
        "the slip acts along the heading instead of sideways",
    ),
    Mutation(
        "moving_clearance_at_the_start_position",
        "bench/run/metrics.py",
        "    return o.positions(t)\n",
        "    return o.positions(np.zeros_like(t))\n",
        (f"{MOVING}::test_the_clearance_metric_uses_the_obstacle_where_it_is_at_each_step",),
        "the clearance of a moving obstacle is measured to where it was at t = 0",
    ),
    Mutation(
        "qp_moving_obstacle_without_feed_forward",
        "methods/qp_ik/method.py",
        "self.l[r] += ff",
        "self.l[r] += 0.0 * ff",
        (f"{MOVING}::test_the_dampers_feed_forward_the_obstacles_velocity",),
        "qp_ik's damper ignores a moving obstacle's own approach speed",
    ),
    Mutation(
        "pinv_moving_obstacle_without_feed_forward",
        "methods/pinv_nullspace.py",
        "rate += damper.feed_forward(n, v_o)",
        "rate += 0.0 * damper.feed_forward(n, v_o)",
        (
            f"{MOVING}::test_the_dampers_feed_forward_the_obstacles_velocity",
            f"{PINV}::test_the_obstacle_task_has_priority_over_a_task_pushing_in",
        ),
        "pinv_nullspace's damper ignores a moving obstacle's own approach speed",
    ),
    Mutation(
        "nmpc_obstacles_frozen_at_the_start",
        "methods/nmpc/params.py",
        "        if self._moving:\n            self.observe_obstacles(t)\n",
        "",
        (f"{MOVING}::test_every_method_reads_a_moving_obstacle_now_and_never_ahead",),
        "nmpc_ms and nmpc keep the obstacles where they were at t = 0",
    ),
    # --- the compiled common steps of pinv_nullspace and qp_ik ---------------------------
    Mutation(
        "pinv_compiled_damping_doubled",
        "methods/pinv_data.py",
        "0.0, damping**2 * (1.0 - smin2 / sigma_min**2))",
        "0.0, (2.0 * damping) ** 2 * (1.0 - smin2 / sigma_min**2))",
        (PINV_STEP,),
        "the compiled pinv step damps with 2 lambda: lambda^2 four times too large",
    ),
    Mutation(
        "pinv_compiled_damping_threshold_not_squared",
        "methods/pinv_data.py",
        "smin2 >= sigma_min**2, 0.0",
        "smin2 >= sigma_min, 0.0",
        (PINV_STEP,),
        "the compiled pinv step compares s_min^2 with sigma_min: a (negative) damping acts "
        "up to s_min = 0.14",
    ),
    Mutation(
        "pinv_compiled_regularisation_raised",
        "methods/pinv_data.py",
        "(lam2 + 1e-12)",
        "(lam2 + 1e-6)",
        (PINV_STEP,),
        "the compiled pinv step regularises J_w J_w^T by 1e-6 instead of 1e-12",
    ),
    Mutation(
        "pinv_compiled_pull_not_projected",
        "methods/pinv_data.py",
        "ca.SX.eye(3), xd - Jw @ z)",
        "ca.SX.eye(3), xd)",
        (PINV_STEP,),
        "the compiled pinv step adds the posture and limit pull z outside the null space "
        "(solves for xd, not xd - J_w z)",
    ),
    Mutation(
        "pinv_compiled_unweighted",
        "methods/pinv_data.py",
        "Jw = J @ ca.diag(w)",
        "Jw = J @ ca.diag(w * 0.0 + 1.0)",
        (PINV_STEP,),
        "the compiled pinv step's least squares ignores the input weights (J_w = J)",
    ),
    Mutation(
        "pinv_compiled_no_feed_forward",
        "methods/pinv_data.py",
        "xd = ff + (p_ref - p) * kp",
        "xd = (p_ref - p) * kp",
        (PINV_STEP,),
        "the compiled pinv step's task velocity drops the reference's feed-forward",
    ),
    Mutation(
        "pinv_compiled_inside_ignores_the_joint_range",
        "methods/pinv_data.py",
        "ca.fmax((ca.DM(lim.q_upper) - q) / dt, zero)",
        "ca.fmax((ca.DM(lim.q_upper) - q) / dt + 1e9, zero)",
        (PINV_STEP,),
        "the compiled pinv step's `inside` ignores the upper joint limits: a command that "
        "crosses one within dt is returned as it is",
    ),
    Mutation(
        "pinv_compiled_inside_by_a_unit",
        "methods/pinv_data.py",
        "inside = ca.mmin(ca.vertcat(u - lo, hi - u)) >= 0",
        "inside = ca.mmin(ca.vertcat(u - lo, hi - u)) >= -1.0",
        (PINV_STEP,),
        "the compiled pinv step's `inside` lets u past its bounds by up to 1 unit",
    ),
    Mutation(
        "pinv_compiled_middle_eigenvalue",
        "methods/pinv_data.py",
        "ca.cos(phi + 2.0 * math.pi / 3.0)",
        "ca.cos(phi + 4.0 * math.pi / 3.0)",
        (
            PINV_STEP,
            "tests/unit/methods/test_compiled_kinematics.py::"
            "test_smallest_eigenvalue_3x3_equals_numpys_down_to_a_singular_matrix",
        ),
        "the compiled pinv step's damping reads the middle eigenvalue of J_w J_w^T, not "
        "the smallest",
    ),
    Mutation(
        "compiled_base_rotation_transposed",
        "methods/common/compiled_kinematics.py",
        "= c, -sn, sn, c, 1.0",
        "= c, sn, -sn, c, 1.0",
        (
            PINV_STEP,
            QP_STEP,
            "tests/unit/methods/test_compiled_kinematics.py::test_input_jacobian_equals_pinocchio",
        ),
        "the compiled steps' input Jacobian rotates the base's velocity by -phi",
    ),
    Mutation(
        "compiled_far_counts_an_obstacle_at_the_end_effector",
        "methods/common/compiled_kinematics.py",
        "d >= r[o], d < 1e-9",
        "d >= r[o], d < -1.0",
        (PINV_STEP, QP_STEP),
        "the compiled `far` counts an obstacle centred on the end-effector as near (the "
        "methods skip it)",
    ),
    Mutation(
        "compiled_limit_repulsion_off",
        "methods/common/null_space_terms.py",
        "rep = ca.fmin(ca.fmax(q, lo), hi) - q",
        "rep = 0.0 * q",
        (PINV_STEP, QP_STEP),
        "the compiled steps' secondary rate has no joint-limit repulsion",
    ),
    Mutation(
        "compiled_posture_pull_off",
        "methods/common/null_space_terms.py",
        "return (home - q) * self.c_posture + rep",
        "return (home - q) * 0.0 + rep",
        (PINV_STEP, QP_STEP),
        "the compiled steps' secondary rate has no posture pull",
    ),
    Mutation(
        "qp_compiled_hessian_regularisation_doubled",
        "methods/qp_ik/data.py",
        "H = J.T @ J + ca.diag(ca.DM(P_u))",
        "H = J.T @ J + 2.0 * ca.diag(ca.DM(P_u))",
        (QP_STEP,),
        "the compiled qp_ik step's H counts the input weights P_u twice",
    ),
    Mutation(
        "qp_compiled_f_without_posture",
        "methods/qp_ik/data.py",
        "f = q_u - J.T @ xd",
        "f = 0.0 * q_u - J.T @ xd",
        (QP_STEP,),
        "the compiled qp_ik step's f drops the posture term q_u",
    ),
    Mutation(
        "qp_compiled_u_free_regularised",
        "methods/qp_ik/data.py",
        "u_free = ca.solve(H, -f)",
        "u_free = ca.solve(H + 1e-6 * ca.SX.eye(robot.nu), -f)",
        (QP_STEP,),
        "the compiled qp_ik step's u_free solves (H + 1e-6 I) u = -f, not H u = -f",
    ),
    Mutation(
        "qp_compiled_tracking_upper_bound_is_ff",
        "methods/qp_ik/data.py",
        "outputs = [p, J, xd, xd,",
        "outputs = [p, J, xd, ff,",
        (QP_STEP,),
        "the compiled qp_ik step's tracking rows' upper bound is the feed-forward, not xd",
    ),
    Mutation(
        "qp_compiled_no_feed_forward",
        "methods/qp_ik/data.py",
        "xd = (p_ref - p) * kp + ff",
        "xd = (p_ref - p) * kp",
        (QP_STEP,),
        "the compiled qp_ik step's task velocity drops the reference's feed-forward",
    ),
    # --- the tolerances of counts and thresholds (issue: last bits of another CPU) ---
    Mutation(
        "saturation_exact",
        "bench/run/plant.py",
        "moved.append(abs(c - v) > tol)",
        "moved.append(c != v)",
        (
            f"{PLANT}::test_a_command_on_its_bound_within_the_tolerance_is_not_saturated",
            f"{PLANT}::test_a_joint_on_its_limit_within_the_tolerance_is_not_clamped",
        ),
        "a command on its bound, or an arm position past its limit, to the last bits counts "
        "as saturated (a CPU's rounding)",
    ),
    Mutation(
        "saturation_tolerance_wide",
        "bench/tolerances.py",
        "SAT_RTOL = 1e-9",
        "SAT_RTOL = 1e-3",
        (f"{PLANT}::test_a_command_on_its_bound_within_the_tolerance_is_not_saturated",),
        "the saturation tolerance is a thousandth of the limit: real clipping goes uncounted",
    ),
    Mutation(
        "active_rate_exact",
        "bench/run/metrics.py",
        "inside = d < scenario.ee_radius - tolerances.DISTANCE_TOL_M",
        "inside = d < scenario.ee_radius",
        (
            "tests/unit/store/test_results.py::test_a_step_on_the_detection_sphere_within_a_micrometre_is_not_inside",
        ),
        "a step on the detection sphere to the last bits counts as inside it",
    ),
    Mutation(
        "criterion_exact",
        "bench/tolerances.py",
        "slack = CRITERION_RTOL * abs(bound) + CRITERION_ATOL",
        "slack = 0.0",
        (
            "tests/unit/scenario/test_success.py::test_a_value_a_last_bit_past_its_bound_still_meets_it",
        ),
        "a success criterion is flipped by a value a last bit past its bound",
    ),
    # --- results: an empty boolean cell is never read as a value ----------------------
    Mutation(
        "results_empty_bool_read_as_false",
        "bench/store/csv_rows.py",
        "low = cells.str.strip().str.lower()",
        'low = cells.str.strip().str.lower().replace("", "false")',
        (
            f"{DAMAGED}::test_an_empty_boolean_cell_is_refused_by_the_full_read[success]",
            f"{DAMAGED}::test_an_empty_boolean_cell_is_refused_by_the_full_read[dirty]",
            f"{DAMAGED}::test_a_damaged_folder_is_refused_naming_the_file_and_the_line[empty_success]",
            f"{DAMAGED}::test_a_damaged_folder_is_refused_naming_the_file_and_the_line[empty_dirty]",
        ),
        "the full read of runs.csv takes an empty boolean cell (success, dirty) for False",
    ),
    Mutation(
        "results_append_check_passes_empty_bool",
        "bench/store/csv_rows.py",
        'return "" if v.lower() in ("true", "false") else "not a boolean (True or False)"',
        'return "" if v.lower() in ("true", "false", "") else "not a boolean (True or False)"',
        (
            f"{DAMAGED}::test_an_empty_boolean_cell_is_refused_by_the_append_check[success]",
            f"{DAMAGED}::test_an_empty_boolean_cell_is_refused_by_the_append_check[dirty]",
        ),
        "the check of rows to be appended to runs.csv lets an empty boolean cell through",
    ),
)
