"""The engines' convergence and resolution measurements, above the engines (floor 3, beside the
study): what chose the MuJoCo model's solver settings (`mujoco_study`: the settings' variants
`mujoco_variants`, the single measurements `mujoco_measurements`) and the Drake model's
(`drake_study`), each written as a document generated from its template (``templates/``, `render`)
into ``docs/``, and the closed loop's tables in ``docs/path_sensor_controller.md``
(`controller_study`): ``python -m compare.convergence --out docs/`` or `write`.

The engine packages hold no measurement program: they build and run the robot; the tests keep the
physics' assertions (tests/test_mujoco_run.py, tests/test_drake_model.py).
"""

from __future__ import annotations

from pathlib import Path

STUDIES = ("mujoco", "drake", "controller")


def write(out_dir: str | Path, which: tuple[str, ...] = STUDIES, log=print) -> list[Path]:
    """Run the measurements of `which` (of STUDIES) and write their documents into `out_dir`
    (``mujoco_convergence.md``, ``drake_convergence.md``, the blocks of
    ``path_sensor_controller.md``); returns the files written."""
    from compare.convergence import controller_study, drake_study, mujoco_study

    modules = {"mujoco": mujoco_study, "drake": drake_study, "controller": controller_study}
    Path(out_dir).mkdir(parents=True, exist_ok=True)  # an unusable folder fails before minutes of runs
    written = []
    for name in which:
        log(f"{name} measurements:")
        written.append(modules[name].write(out_dir, log=log))
        log(f"written {written[-1]}")
    return written
