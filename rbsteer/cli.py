"""The `rbsteer` command line: argparse only; each subcommand calls library functions."""

from __future__ import annotations

import argparse
import sys

__all__ = ["main"]


def _verify(args) -> int:
    from design.ledger import verify
    from design.loader import load_designs
    from design.report import markdown, table, to_json

    designs = load_designs(args.design)
    claims = verify(designs)
    if args.report:
        from design.paper.notes import EXPLANATIONS

        try:
            with open(args.report, "w", encoding="utf-8") as fh:
                fh.write(markdown(claims, EXPLANATIONS))
        except OSError as exc:
            return _fail(f"cannot write report {args.report}: {exc.strerror}")
    print(to_json(claims) if args.json else table(claims))
    failed = [c for c in claims if c.requirement and c.verdict == "fails"]
    return 1 if failed else 0


def _fail(message: str) -> int:
    print(f"rbsteer: error: {message}", file=sys.stderr)
    return 2


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="rbsteer",
        description="Verify a rigid-body steering design's claims, and lower it to C.")
    sub = p.add_subparsers(dest="command", required=True)
    v = sub.add_parser(
        "verify", help="check every claim of the designs (exit 0: requirements hold, 1: one fails, 2: bad input)",
        description="Decide every claim of the paper and of the designs. Exit 0 when every design's "
                    "V-dot identity holds, 1 when one fails, 2 for bad input.")
    v.add_argument("--design", action="append", metavar="NAME_OR_FILE", default=[],
                   help="built-in design name or design file (repeatable; default: every built-in)")
    v.add_argument("--json", action="store_true", help="print the claims as JSON")
    v.add_argument("--report", metavar="FILE.md", help="also write a Markdown report")
    v.set_defaults(run=_verify)
    return p


def main(argv=None) -> int:
    from design.errors import RbsteerError

    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except RbsteerError as exc:
        return _fail(str(exc))


if __name__ == "__main__":
    sys.exit(main())
