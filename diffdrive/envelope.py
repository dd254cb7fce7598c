"""`diffdrive envelope`: the robot's speed limit before sliding, for every turn radius.

    diffdrive envelope [--params FILE.toml] [--param NAME=VALUE ...] [--radii R1,R2,...]
                       [--engine-radii R1,R2,... | none] [--jobs N] [--executor dask --scheduler ADDR] --out DIR

`add_parser(sub)` adds the subcommand to `diffdrive.cli`'s parser; `cmd_envelope(args)` runs it.
"""

# Only the standard library at module level, as diffdrive.cli: the parser is built without loading
# the models.
from __future__ import annotations

import sys
from pathlib import Path


def add_parser(sub) -> None:
    """The ``envelope`` subcommand on `sub` (an argparse subparsers object)."""
    from diffdrive.cli import _param_args, _pool_args

    sp = sub.add_parser(
        "envelope", help="how fast the robot may turn: the speed limit before sliding for every turn radius",
        description="For turn radii from the tightest the robot drives (both wheels forward, R > l) to straight "
                    "ahead: the largest speed before sliding (the determinate turn limit, with its binding "
                    "constraint), eq. (8)'s and eq. (13)'s speeds beside it, and both engines' observed sliding "
                    "onsets at a few radii (the validity map's ramps; resumable). Writes DIR/envelope.csv, "
                    "envelope.png/.svg and envelope.md (docs/envelope.md).")
    _param_args(sp)
    sp.add_argument("--radii", metavar="R1,R2,...",
                    help="turn radii of A in m, each above l; inf: straight ahead (default: 40 log-spaced from "
                         "1.01 l to 1000 l, then straight ahead)")
    sp.add_argument("--engine-radii", metavar="R1,R2,...",
                    help="radii (m, above l) at which MuJoCo and Drake run a ramp each; none: no engine runs "
                         "(default: 1.25 l, 2.5 l, 5 l and 25 l)")
    sp.add_argument("--out", required=True, metavar="DIR",
                    help="envelope folder (required): new, empty, or an envelope folder, which is resumed")
    _pool_args(sp, "engine points")
    sp.set_defaults(fn=cmd_envelope)


def cmd_envelope(args) -> None:
    """Check every input, run (or resume) the envelope, render its figure and summary."""
    from diffdrive.checks import refuse_inside
    from diffdrive.commands import _check_pool, default_jobs, load_params

    pool_jobs = _check_pool(args)  # the local jobs, where it returns them
    p = load_params(args)
    from compare.envelope import MAX_ENGINE_RADII, check_out_dir, parse_radii, run_envelope
    from robot.errors import UserError

    if not str(args.out).strip():
        raise UserError("--out: empty path")
    refuse_inside(Path(args.out), "envelope", "--out")
    check_out_dir(Path(args.out))
    radii = parse_radii(args.radii, "--radii", p) if args.radii is not None else None
    engine_radii = None
    if args.engine_radii is not None:
        engine_radii = [] if args.engine_radii.strip().lower() == "none" else parse_radii(
            args.engine_radii, "--engine-radii", p, allow_straight=False, limit=MAX_ENGINE_RADII)
    jobs = pool_jobs or (args.jobs if args.jobs is not None else default_jobs())
    from reports.envelope.render import headline, read, render

    out = Path(args.out)
    run_envelope(p, out, radii, engine_radii, jobs=jobs, executor=args.executor, scheduler=args.scheduler,
                 source=args.params)
    files = render(out)
    print(headline(read(out)[0]))
    print(f"envelope: {out / 'envelope.csv'}, " + ", ".join(str(f) for f in files), file=sys.stderr)
