"""What more than one method family uses: CasADi's code generator and its disk cache
(`codegen`), a CasADi function called on preallocated buffers (`buffered_call`), the
forward kinematics as CasADi expressions from the robot's Pinocchio model
(`casadi_kinematics`), and the compiled per-step kinematics and obstacle test built from
them (`compiled_kinematics`).

It may import `mmbench.robots` and `mmbench.methods.base` only, never a method family:
loading `qp_ik`, `pinv_nullspace` or `lm_net` loads this package, not `nmpc`
(`tests/contract/test_layers.py`).
"""
