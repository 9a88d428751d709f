"""The `rbsteer` command line: argparse only; each subcommand calls library functions."""

from __future__ import annotations

import argparse
import sys

__all__ = ["main", "build_parser"]

DEFAULT_OUT = "generated_c"


def _designs(args):
    from design.loader import load_designs

    return load_designs(args.design)


def _verify(args) -> int:
    from design.ledger import verify
    from design.report import markdown, table, to_json

    claims = verify(_designs(args))
    if args.report:
        from design.paper.notes import EXPLANATIONS

        try:
            with open(args.report, "w", encoding="utf-8") as fh:
                fh.write(markdown(claims, EXPLANATIONS))
        except OSError as exc:
            return _fail(f"cannot write report {args.report}: {exc.strerror}")
    print(to_json(claims) if args.json else table(claims))
    return 1 if any(c.requirement and c.verdict == "fails" for c in claims) else 0


def _generate(args) -> int:
    from codegen.generate import check, generate

    designs = _designs(args)
    if args.check:
        res = check(designs, args.out, args.method)
        for label, names in (("differs", res.differ), ("missing", res.missing), ("stale", res.stale)):
            for name in names:
                print(f"{label}: {args.out}/{name}")
        print(f"generate --check: {'up to date' if res.ok else 'out of date'} ({args.out})")
        return 0 if res.ok else 1
    files = generate(designs, args.out, args.method)
    print(f"wrote {len(files)} files to {args.out}")
    return 0


def _harness(args) -> int:
    from harness.run import run_harness

    failed = False
    for d in _designs(args):
        for real in args.real:
            res = run_harness(d, real, args.method, sanitize=args.sanitize)
            print(f"== {d.name} ({real}) ==")
            for m in res.modes:
                print(m.output)
            failed |= not res.ok
    return 1 if failed else 0


def _build(args) -> int:
    from rbsteer.pipeline import build

    return build(args.out, args.method, args.real)


def _fail(message: str) -> int:
    print(f"rbsteer: error: {message}", file=sys.stderr)
    return 2


def _design_arg(p):
    p.add_argument("--design", action="append", metavar="NAME_OR_FILE", default=[],
                   help="built-in design name or design file (repeatable; default: every built-in)")


def _method_arg(p):
    p.add_argument("--method", choices=("rk4", "euler"), default="rk4",
                   help="fixed-step method that advances xi over one sample in step (default rk4)")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="rbsteer",
        description="Verify a rigid-body steering design's claims, lower it to C, and check the C.")
    sub = p.add_subparsers(dest="command", required=True)

    v = sub.add_parser(
        "verify", help="check every claim of the designs (exit 0: requirements hold, 1: one fails, 2: bad input)",
        description="Decide every claim of the paper and of the designs. Exit 0 when every design's "
                    "V-dot identity holds, 1 when one fails, 2 for bad input.")
    _design_arg(v)
    v.add_argument("--json", action="store_true", help="print the claims as JSON")
    v.add_argument("--report", metavar="FILE.md", help="also write a Markdown report")
    v.set_defaults(run=_verify)

    g = sub.add_parser(
        "generate", help="regenerate the C controllers from the symbolic spec",
        description="Lower each design to C (CasADi code generation inside a Jinja2-rendered API). A design "
                    "is generated only if its V-dot requirement holds. Output is byte-identical run to run.")
    _design_arg(g)
    _method_arg(g)
    g.add_argument("--out", default=DEFAULT_OUT, metavar="DIR", help=f"output folder (default {DEFAULT_OUT})")
    g.add_argument("--check", action="store_true",
                   help="regenerate in a temporary folder; exit 1 listing the files that differ from DIR")
    g.set_defaults(run=_generate)

    h = sub.add_parser(
        "harness", help="build and run the C harness against Python",
        description="Generate each design's C afresh, compile it with the system C compiler (warnings are "
                    "errors), and run mode 1 (vectors) and mode 2 (closed loop). Exit 1 on any failure.")
    _design_arg(h)
    _method_arg(h)
    h.add_argument("--real", action="append", choices=("double", "float"), default=None,
                   help="precision of the C build (repeatable; default double)")
    h.add_argument("--sanitize", action="store_true", help="build with -fsanitize=address,undefined")
    h.set_defaults(run=_harness)

    b = sub.add_parser(
        "build", help="the main job: verify, generate, build and run the harness for every built-in design",
        description="Verify every built-in design, generate its C into --out, build that folder with its "
                    "Makefile, and run the harness; print one summary. Exit 1 if any stage fails.")
    _method_arg(b)
    b.add_argument("--out", default=DEFAULT_OUT, metavar="DIR", help=f"output folder (default {DEFAULT_OUT})")
    b.add_argument("--real", action="append", choices=("double", "float"), default=None,
                   help="precision of the harness runs (repeatable; default double)")
    b.set_defaults(run=_build)
    return p


def main(argv=None) -> int:
    from design.errors import RbsteerError

    args = build_parser().parse_args(argv)
    if getattr(args, "real", None) is None and "real" in vars(args):
        args.real = ["double"]
    try:
        return args.run(args)
    except RbsteerError as exc:
        return _fail(str(exc))


if __name__ == "__main__":
    sys.exit(main())
