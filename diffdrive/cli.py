"""The `diffdrive` command line.

    diffdrive params [--param NAME=VALUE ...] [--params FILE.toml] [--save FILE.toml]
    diffdrive run SCENARIO --model {analytic,mujoco,drake} [--param ...] [--params FILE] [--duration S] --out DIR
                  [--rrd FILE]
    diffdrive study [--quick] [--out DIR] [--jobs N] [--executor {local,dask} --scheduler ADDRESS]
    diffdrive report DIR [--readme README.md]
    diffdrive mjcf --out robot.xml [--param ...] [--params FILE]
    diffdrive bench [--json FILE] [--quick]

Errors exit with status 2 and one readable line; set DIFFDRIVE_DEBUG=1 for a traceback.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from robot.errors import UserError
from robot.params import Params, parse_assignment

MODELS = ("analytic", "mujoco", "drake")


def load_params(args) -> Params:
    """Paper defaults, then --params FILE, then each --param NAME=VALUE in order."""
    p = Params.load_toml(args.params) if getattr(args, "params", None) else Params()
    changes = dict(parse_assignment(a) for a in (getattr(args, "param", None) or []))
    return p.replace(**changes) if changes else p


def run_model(p: Params, scenario_name: str, model: str, duration_s: float | None = None):
    """Run one scenario with one model; returns a `robot.results.RunResult`."""
    from robot import scenarios

    scenario = scenarios.get(scenario_name)
    if model == "analytic":
        from analytic.reference import simulate

        return simulate(p, scenario, duration_s)
    if model == "mujoco":
        try:
            from mujoco_model.run import run_scenario
        except ImportError as exc:
            raise UserError(f"the MuJoCo model is not available: {exc}") from None
        return run_scenario(p, scenario, duration_s)
    if model == "drake":
        try:
            from drake_model.run import run_scenario as run_drake_scenario
        except ImportError as exc:
            raise UserError(f"the Drake model is not available: {exc}") from None
        return run_drake_scenario(p, scenario, duration_s)
    raise UserError(f"unknown model {model!r}; known: {', '.join(MODELS)}")


def _cmd_params(args) -> None:
    p = load_params(args)
    print(p.describe())
    if args.save:
        p.save_toml(args.save)
        print(f"saved to {args.save}")


def _cmd_run(args) -> None:
    from compare.sweeps import SWEEPS

    if args.scenario in SWEEPS:  # a sweep of the study, on the paper's parameters
        if args.param or args.params or args.duration is not None or args.rrd:
            raise UserError(f"{args.scenario} runs on the paper's parameters: --param, --params, --duration "
                            "and --rrd do not apply (use the study's tables or its recordings)")
        from compare.sweeps import run_sweep

        t0 = time.perf_counter()
        table = run_sweep(args.scenario, args.model, args.out, quick=args.quick, jobs=args.jobs)
        print(f"{args.scenario} / {args.model}: {len(table)} points ({time.perf_counter() - t0:.1f} s wall) "
              f"-> {args.out}/sweep.parquet, summary.json")
        return
    p = load_params(args)
    if args.duration is not None and not args.duration > 0:
        raise UserError(f"--duration {args.duration}: must be > 0 s")
    t0 = time.perf_counter()
    result = run_model(p, args.scenario, args.model, args.duration)
    out = result.write(args.out)
    if args.rrd:
        from reports.recording import record_runs
        from robot import scenarios

        record_runs({result.model: result}, args.rrd, path=scenarios.get(args.scenario).path,
                    title=f"{args.scenario} / {args.model}")
    final = result.final()
    print(f"{args.scenario} / {args.model}: {len(result.t)} rows, t = {final['t_s']:.3f} s, "
          f"x = {final['x_m']:.3f} m, V = {final['V_m_s']:.3f} m/s "
          f"({time.perf_counter() - t0:.1f} s wall) -> {out}/timeseries.parquet, summary.json")


def _cmd_study(args) -> None:
    from compare.study import run_study

    if args.executor == "dask" and not args.scheduler:
        raise UserError("--executor dask needs --scheduler ADDRESS (e.g. tcp://127.0.0.1:8786)")
    out = Path(args.out)
    run_study(out_dir=out, quick=args.quick, jobs=args.jobs, command=" ".join(["diffdrive"] + sys.argv[1:]),
              executor=args.executor, scheduler=args.scheduler)
    publish(out)


def publish(study_dir: Path) -> None:
    """The recordings and the report of a finished study folder (its data are already safe on disk)."""
    from reports.recording import record_study
    from reports.report import build_report

    record_study(study_dir)
    out = build_report(study_dir)
    print(f"report: {out['html']}, recordings: {study_dir / 'recordings'}", file=sys.stderr)


def _cmd_report(args) -> None:
    from reports.report import build_report

    out = build_report(Path(args.dir), readme=Path(args.readme) if args.readme else None)
    print(f"wrote {out['md']} and {out['html']}")


def _cmd_bench(args) -> None:
    from diffdrive.bench import run_bench

    run_bench(args.json, quick=args.quick)


def _cmd_mjcf(args) -> None:
    p = load_params(args)
    try:
        from mujoco_model.build import export_xml
    except ImportError as exc:
        raise UserError(f"the MuJoCo model is not available: {exc}") from None
    export_xml(p, args.out)
    print(f"wrote {args.out}")


def _parser() -> argparse.ArgumentParser:
    from robot.scenarios import SCENARIOS

    ap = argparse.ArgumentParser(prog="diffdrive", description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)

    def param_args(sp):
        sp.add_argument("--param", action="append", metavar="NAME=VALUE",
                        help="override one parameter (SI units; see `diffdrive params`)")
        sp.add_argument("--params", metavar="FILE.toml", help="parameter file (missing names: paper defaults)")

    sp = sub.add_parser("params", help="print every parameter with value and unit")
    param_args(sp)
    sp.add_argument("--save", metavar="FILE.toml", help="also write the set as TOML")
    sp.set_defaults(fn=_cmd_params)

    from compare.sweeps import SWEEPS

    sp = sub.add_parser("run", help="run one scenario with one model")
    sp.add_argument("scenario", help="one of: " + ", ".join(list(SCENARIOS) + list(SWEEPS)))
    sp.add_argument("--model", choices=MODELS, default="analytic")
    param_args(sp)
    sp.add_argument("--duration", type=float, metavar="S", help="run length in s (default: the scenario's)")
    sp.add_argument("--out", required=True, metavar="DIR", help="output folder")
    sp.add_argument("--rrd", metavar="FILE", help="also write a rerun recording of the run")
    sp.add_argument("--quick", action="store_true", help="sweeps only: the study's reduced sweep")
    sp.add_argument("--jobs", type=int, default=os.cpu_count() or 1, metavar="N", help="sweeps only: processes")
    sp.set_defaults(fn=_cmd_run)

    sp = sub.add_parser("study", help="run the validation study (both models, all scenarios)")
    sp.add_argument("--quick", action="store_true", help="reduced sweeps (what CI runs)")
    sp.add_argument("--out", default="runs/latest", metavar="DIR")
    sp.add_argument("--jobs", type=int, default=os.cpu_count() or 1, metavar="N",
                    help="parallel processes for the sweeps (default: all cores)")
    sp.add_argument("--executor", choices=("local", "dask"), default="local",
                    help="where sweep points run: local processes or a Dask cluster")
    sp.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler address, with --executor dask")
    sp.set_defaults(fn=_cmd_study)

    sp = sub.add_parser("report", help="rebuild report.md and report.html from a finished study folder")
    sp.add_argument("dir", metavar="DIR", help="a study folder (diffdrive study --out DIR)")
    sp.add_argument("--readme", metavar="README.md", help="also refresh the README's generated verdict block")
    sp.set_defaults(fn=_cmd_report)

    sp = sub.add_parser("bench", help="measure speed ratios (prints a table; not a test)")
    sp.add_argument("--json", metavar="FILE", help="also write the results as JSON")
    sp.add_argument("--quick", action="store_true", help="skip the full-study timing")
    sp.set_defaults(fn=_cmd_bench)

    sp = sub.add_parser("mjcf", help="export the MuJoCo model as MJCF XML")
    param_args(sp)
    sp.add_argument("--out", required=True, metavar="robot.xml")
    sp.set_defaults(fn=_cmd_mjcf)
    return ap


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        args.fn(args)
    except UserError as exc:
        print(f"diffdrive: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into `head` and the like
        return 0
    except KeyboardInterrupt:
        print("diffdrive: interrupted; nothing was written for the unfinished run", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug: say so in one line, keep the traceback for DIFFDRIVE_DEBUG
        if os.environ.get("DIFFDRIVE_DEBUG"):
            raise
        print(f"diffdrive: internal error: {type(exc).__name__}: {exc} (set DIFFDRIVE_DEBUG=1 for a traceback)",
              file=sys.stderr)
        return 3
    return 0


if __name__ == "__main__":
    sys.exit(main())
