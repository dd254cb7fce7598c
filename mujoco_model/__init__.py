"""The MuJoCo contact model of the paper's robot: the independent reference for the reduced model.

``build`` makes the model from `Params` with `mujoco.MjSpec`; ``run`` runs scenarios;
``settings`` holds the solver settings; ``convergence`` is the study that chose them.
This package never uses the ``analytic`` package or any of the paper's equations of motion.
"""

from mujoco_model.settings import MujocoSettings

__all__ = ["MujocoSettings"]
