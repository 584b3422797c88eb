"""Motion-control methods, one module each, behind `methods.base.Method`.

The registry (`methods.registry.METHODS`) is data; see there to add a method.
"""

from mmbench.methods.base import Command, Method, Observation
from mmbench.methods.registry import METHODS, MethodEntry, available_methods, make_method

__all__ = [
    "Command",
    "Method",
    "Observation",
    "METHODS",
    "MethodEntry",
    "available_methods",
    "make_method",
]
