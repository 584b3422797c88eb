"""What more than one method family uses: CasADi's code generator and its disk cache
(`codegen`), a CasADi function called on preallocated buffers (`buffered_call`), the
forward kinematics as CasADi expressions from the robot's Pinocchio model
(`casadi_kinematics`), the compiled per-step kinematics and obstacle test built from
them (`compiled_kinematics`), a QP problem and result with one status for every solver
(`qp`), the obstacle velocity damper and the side geometry of going round an obstacle
(`obstacle_damper`), the posture and joint-limit pull of the null-space methods
(`null_space_terms`) and the reference sampled on the control grid (`reference_grid`).

It may import `mmbench.robots`, `mmbench.methods.base` and `mmbench.methods.task` only,
never a method family: loading `qp_ik`, `pinv_nullspace` or `lm_net` loads this package,
not `nmpc` (`tests/contract/test_layers.py`).
"""
