"""``python -m telerehab``: reproduce a paper experiment from Python, optionally plotted.

    python -m telerehab list
    python -m telerehab reproduce mtdpc-sim2 [--json] [--plot out.png]

Exit codes: 0 every acceptance line holds, 1 one failed, 2 an error (one line on stderr,
``telerehab: error: ...``: unknown reproduction, a figure that cannot be written, usage).
Output into a closed pipe (``... | head``) ends quietly, with exit code 0.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import telerehab


def _run(args: argparse.Namespace) -> int:
    if args.command == "list":
        print("\n".join(telerehab.reproductions()))
        return 0
    result = telerehab.reproduce(args.name)
    if args.json:
        print(json.dumps(result.metrics))
    else:
        for check in result.acceptance:
            print(f"[{'ok' if check['passed'] else 'FAIL'}] {check['line']}")
    sys.stdout.flush()
    if args.plot:
        from telerehab import plot

        written = plot.save(result, args.plot)
        print(f"telerehab: wrote the figure {written}", file=sys.stderr)
    return 0 if result.accepted else 1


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
        code = _run(args)
        sys.stdout.flush()
        return code
    except BrokenPipeError:
        # The reader (e.g. `head`) closed the pipe: stop quietly. stdout goes to /dev/null so
        # that the interpreter's final flush does not report the same error again.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except (telerehab.TelerehabError, ImportError, KeyError) as e:
        # A plain KeyError's str() is its repr (quoted); print the message itself.
        message = e.args[0] if type(e) is KeyError and e.args else e
        print(f"telerehab: error: {message}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
