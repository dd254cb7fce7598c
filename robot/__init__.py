"""The robot and its task, shared by every model (the bottom floor of the house): the one parameter
object, the mass layout, the reference path, the line sensor, the controller of eq. (9), the
onset definitions, the scenarios and the result types. Imports nothing of this project's above it."""

from robot.errors import UserError
from robot.params import Params

__all__ = ["Params", "UserError"]
