"""An artificial potential field controller for mmbench (`--method potential_field`)."""

from mmbench_potential_field.method import PotentialField

__all__ = ["PotentialField"]
