"""``python -m diffdrive.bench.doc BENCH.json [--out FILE]``: a saved bench result (``diffdrive
bench --json``) rendered as the generated document (`diffdrive.bench.render.document`; default:
the repository's ``docs/performance_measured.md``). Nothing is measured here."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from diffdrive.bench.render import DOC, write_document


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m diffdrive.bench.doc",
                                 description="Render a `diffdrive bench --json` result as the performance document.")
    ap.add_argument("bench_json", metavar="BENCH.json", help="a result written by `diffdrive bench --json`")
    ap.add_argument("--out", default=str(DOC), help=f"the document to write (default: {DOC.name} in docs/)")
    args = ap.parse_args(argv)
    try:
        result = json.loads(Path(args.bench_json).read_text())
        if not isinstance(result, dict) or "entries" not in result:
            raise ValueError("not a bench result (no entries)")
        write_document(result, args.out)
    except (OSError, ValueError, KeyError, TypeError) as exc:
        print(f"error: cannot render {args.bench_json} into {args.out}: {exc}", file=sys.stderr)
        return 2
    print(f"written {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
