"""Differential IK as a QP: each step, the joint and base velocities that best track the
reference's velocity plus a proportional correction, within the robot's limits, with a
velocity damper per obstacle inside its influence distance (`method`); its settings
(`settings`), the QP's matrices laid out once and updated in place (`data`), and the
solver behind it (`backends`: OSQP's or DAQP's own API, or qpsolvers).
"""

from mmbench.methods.qp_ik.method import INF, QpIk
from mmbench.methods.qp_ik.settings import QpIkSettings

__all__ = ["INF", "QpIk", "QpIkSettings"]
