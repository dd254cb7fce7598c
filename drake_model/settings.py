"""Solver and modelling settings of the Drake contact model (one small frozen object).

Mirrors ``mujoco_model.settings``; the reasons for the defaults are measured in
``docs/drake_model.md``.
"""

from __future__ import annotations

from dataclasses import dataclass

from robot.settings_base import CASTER_RADIUS_M, Settings

# "tamsi" is not offered: Drake's PD-controlled actuators (our motors) are not supported by the
# TAMSI solver, and TAMSI is deprecated for removal. "similar" runs (same SAP solver as "lagged")
APPROXIMATIONS = ("lagged", "sap", "similar")


@dataclass(frozen=True)
class DrakeSettings(Settings):
    """Everything about the Drake model that is not a physical parameter of the paper.

    ==============================  ===================================================================
    time_step (s)                   MultibodyPlant's discrete step; 1/control_rate must be a whole
                                    multiple of it
    discrete_contact_approximation  "lagged" (default), "sap" or "similar" (Drake's convex
                                    approximations of compliant point contact)
    point_stiffness (N/m)           stiffness of one contact *pair* (wheel-floor, caster-floor); each
                                    geometry is given twice this (Drake combines stiffnesses in series)
    hunt_crossley_dissipation (s/m) Hunt-Crossley dissipation d of a pair, normal force
                                    k x (1 + d xdot) ("lagged", "similar"; ignored by "sap")
    relaxation_time (s)             SAP's linear Kelvin-Voigt time constant tau, normal force
                                    k (x + tau xdot) ("sap" only)
    stiction_tolerance (m/s)        slip speed below which "lagged"/"similar" regularise Coulomb
                                    friction (SAP regularises by itself)
    sap_near_rigid_threshold        SAP's near-rigid regime beta (Drake's default 1.0)
    caster_radius (m)               radius of the smooth sphere at C2 (MuJoCo's: CASTER_RADIUS_M)
    settle_s (s)                    settling at zero voltage before t = 0 (contacts find equilibrium)
    rolling_sign_speed (rad/s)      eps of the smooth sign tanh(phidot / eps) of rolling resistance
    max_speed                       exploding-state guard: |v| above this (SI) fails the run
    ==============================  ===================================================================
    """

    time_step: float = 1e-3
    discrete_contact_approximation: str = "lagged"
    point_stiffness: float = 2.0e5
    hunt_crossley_dissipation: float = 60.0
    relaxation_time: float = 0.006
    stiction_tolerance: float = 1e-4
    sap_near_rigid_threshold: float = 1.0
    caster_radius: float = CASTER_RADIUS_M
    settle_s: float = 0.5
    rolling_sign_speed: float = 0.01
    max_speed: float = 1e3

    KIND = "drake"

    def __post_init__(self) -> None:
        self._one_of("discrete_contact_approximation", APPROXIMATIONS)
        self._positive("time_step", "point_stiffness", "relaxation_time", "stiction_tolerance", "caster_radius",
                       "rolling_sign_speed", "max_speed")
        self._non_negative("hunt_crossley_dissipation", "sap_near_rigid_threshold", "settle_s")


DEFAULT = DrakeSettings()
