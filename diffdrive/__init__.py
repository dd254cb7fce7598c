"""What both models share: parameters, reference path, line sensor, controller, results, CLI."""

from diffdrive.errors import UserError
from diffdrive.params import Params

__all__ = ["Params", "UserError"]
