"""``python -m compare.convergence [--out DIR] [--only mujoco|drake|controller]``: run the engines'
convergence measurements and the closed loop's, and write their documents
(`compare.convergence.write`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from compare.convergence import STUDIES, write
from robot.errors import UserError

DOCS = Path(__file__).resolve().parents[2] / "docs"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m compare.convergence", description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(DOCS), help="folder of the documents (default: the repository's docs/)")
    ap.add_argument("--only", choices=STUDIES, action="append", help="only these measurements (repeatable)")
    args = ap.parse_args(argv)
    try:
        write(args.out, tuple(args.only or STUDIES))
    except UserError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"error: cannot write into {args.out}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
