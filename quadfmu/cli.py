"""The `quadfmu` console command."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _cmd_build(args) -> int:
    from quadfmu.build import build_all

    build_all(Path(args.out), force=args.force)
    return 0


def _cmd_validate(args) -> int:
    from quadfmu.build import validate_all

    results = validate_all(Path(args.out))
    if not results:
        print(f"no FMUs in {args.out}: run `quadfmu build` first", file=sys.stderr)
        return 1
    bad = 0
    for name, problems in results.items():
        if problems:
            bad += 1
            for pr in problems:
                print(f"{name}: {pr}")
        else:
            print(f"{name}: ok")
    return 1 if bad else 0


def _cmd_demo(args) -> int:
    from quadfmu.demo import run_demo

    return run_demo(Path(args.out))


def build_parser() -> argparse.ArgumentParser:
    from quadfmu.build import DEFAULT_OUT

    parser = argparse.ArgumentParser(prog="quadfmu", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("build", help="build every FMU into build/fmus/ (only what changed)")
    p.add_argument("--out", default=str(DEFAULT_OUT), help="output folder (default build/fmus)")
    p.add_argument("--force", action="store_true", help="rebuild even if the sources are unchanged")
    p.set_defaults(func=_cmd_build)

    p = sub.add_parser("validate", help="fmpy.validation on every built FMU (exit 1 on any problem)")
    p.add_argument("--out", default=str(DEFAULT_OUT), help="folder with the FMUs (default build/fmus)")
    p.set_defaults(func=_cmd_validate)

    p = sub.add_parser("demo", help="the main job: a run with plots")
    p.add_argument("--out", default="out/demo", help="output folder")
    p.set_defaults(func=_cmd_demo)

    try:  # the orchestrator's generic commands (run, info)
        from orchestrator.cli import add_run_subcommands
    except ImportError:
        pass
    else:
        add_run_subcommands(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
