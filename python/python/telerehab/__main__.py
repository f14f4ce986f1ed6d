"""``python -m telerehab``: reproduce a paper experiment from Python, optionally plotted.

    python -m telerehab list
    python -m telerehab reproduce mtdpc-sim2 [--json] [--plot out.png]
"""

from __future__ import annotations

import argparse
import json
import sys

import telerehab


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m telerehab", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="list the reproductions")
    rep = sub.add_parser("reproduce", help="run a reproduction and check its acceptance lines")
    rep.add_argument("name", help="reproduction name, e.g. mtdpc-sim2")
    rep.add_argument("--json", action="store_true", help="print the metrics as one JSON object")
    rep.add_argument("--plot", metavar="FILE", help="write the reproduction's figure (PNG, PDF, SVG)")
    args = parser.parse_args(argv)
    try:
        if args.command == "list":
            print("\n".join(telerehab.reproductions()))
            return 0
        result = telerehab.reproduce(args.name)
        if args.json:
            print(json.dumps(result.metrics))
        else:
            for check in result.acceptance:
                print(f"[{'ok' if check['passed'] else 'FAIL'}] {check['line']}")
        if args.plot:
            from telerehab import plot

            plot.save(result, args.plot)
        return 0 if result.accepted else 1
    except (telerehab.TelerehabError, ImportError, KeyError) as e:
        print(f"telerehab: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
