"""`diffdrive check STUDY (--baseline OLD_STUDY | --expect FILE.toml) [--junit FILE.xml] [--summary FILE.md]`:
agreement as a CI gate (`compare.gate`, `reports.gate`; docs/ci.md).

Exit status: 0 when no question regressed or broke an expectation, 1 when one did (each listed with
both numbers), 2 for bad input (a folder that is not a study, studies of different robots or
settings without --allow-different, an unknown name in the expectations).
"""

# Only the standard library at module level (the CLI's start-up stays fast).
from __future__ import annotations

import os
import sys
from pathlib import Path

HELP = ("gate a study: exit 1 when a question regressed against a baseline study or broke your expectations "
        "(docs/ci.md)")


def add_parser(sub) -> None:
    sp = sub.add_parser("check", help=HELP, description=__doc__.split("\n\n")[0] + "\n\n" + HELP)
    sp.add_argument("study", metavar="STUDY", help="the study folder to check (what `diffdrive study` wrote)")
    how = sp.add_mutually_exclusive_group(required=True)
    how.add_argument("--baseline", metavar="OLD_STUDY",
                     help="a study folder to compare with: a worse outcome, a missing question or a value moved "
                          "beyond its measured tolerance fails (required: this or --expect)")
    how.add_argument("--expect", metavar="FILE.toml",
                     help="your acceptance bounds: [[expect]] tables with criterion/metric/case patterns and "
                          "outcome, max, min or within (docs/ci.md; required: this or --baseline)")
    sp.add_argument("--allow-different", action="store_true",
                    help="compare studies of different robots or settings (default: refuse)")
    sp.add_argument("--junit", metavar="FILE.xml",
                    help="also write JUnit XML, one test case per question (default: none)")
    sp.add_argument("--summary", metavar="FILE.md",
                    help="also write the Markdown summary here (it is always appended to $GITHUB_STEP_SUMMARY "
                         "when that is set; default: none)")
    sp.set_defaults(fn=cmd_check)


def _write(path: str, text: str, append: bool = False) -> None:
    from robot.errors import UserError

    target = Path(path)
    try:
        if append:
            with target.open("a", encoding="utf-8") as fh:
                fh.write(text)
        else:
            tmp = target.with_name(f".{target.name}.tmp")
            tmp.write_text(text, encoding="utf-8")
            tmp.replace(target)
    except OSError as exc:
        raise UserError(f"cannot write {target}: {exc.strerror or exc}") from None


def cmd_check(args) -> int:
    from compare import gate
    from diffdrive.checks import check_output_file
    from reports.gate import junit_xml, markdown

    for path, kind, option in ((args.junit, "junit", "--junit"), (args.summary, "check-summary", "--summary")):
        if path is not None:
            check_output_file(path, kind, option)  # never over a study's file, nor another file's
    new = gate.load_study(args.study)
    if args.baseline is not None:
        result = gate.against_baseline(new, gate.load_study(args.baseline, "--baseline"), args.allow_different)
        reference = f"baseline {args.baseline}"
    else:
        result = gate.against_expectations(new, gate.load_expectations(args.expect), f"--expect {args.expect}")
        reference = f"expectations {args.expect}"
    data = result.to_dict()
    if args.junit:
        _write(args.junit, junit_xml(data, args.study))
    text = markdown(data, args.study, reference)
    if args.summary:
        _write(args.summary, text)
    if os.environ.get("GITHUB_STEP_SUMMARY"):
        _write(os.environ["GITHUB_STEP_SUMMARY"], text + "\n", append=True)
    failed = result.failed
    for c in failed:
        print(f"FAIL {c.name}: {'; '.join(c.reasons)}", file=sys.stderr)
    print(f"diffdrive check: {len(result.cases) - len(failed)} of {len(result.cases)} questions passed against "
          f"{reference}" + (f", {len(failed)} failed" if failed else ""), file=sys.stderr)
    return 1 if failed else 0
