"""A second, independent contact model of the paper's robot in Drake (`MultibodyPlant`, point contact).

Built from the same `robot.params.Params` and mass layout (`robot.mass_layout`) as the
MuJoCo model, driven by the same sensor, controller and scenarios, and writing the same
`robot.results.RunResult` columns. It never imports `analytic`. See ``docs/drake_model.md``.

``build`` makes the plant, ``motor`` the motor law, ``simulation`` steps one robot control tick by
control tick, ``run`` runs scenarios (the control loop), ``columns`` turns its raw log rows into the
result's columns, ``settings`` holds the solver settings.
"""
