"""Command line: ``run SCENARIO`` and ``info FMU|RUNDIR``.

The project's console command registers these with
``orchestrator.cli.add_run_subcommands(subparsers, summary_hook=...)`` and then
calls ``sys.exit(args.func(args))``.  Standalone: ``python -m orchestrator run ...``.

Exit codes: 0 completed (or stopped by a non-failure condition), 1 failed or
crashed, 2 bad input (nothing was run: a busy or unusable --out included), 130
interrupted (SIGINT, Ctrl-C), 143 terminated (SIGTERM); run.json records the same.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Callable

from .options import EXECUTORS, RunOptions   # a dataclass: no numpy, no fmpy

def add_run_subcommands(subparsers, summary_hook: Callable | None = None) -> None:
    """Register ``run`` and ``info`` on an argparse subparsers object.

    ``summary_hook(result: RunResult) -> str | None``: extra text for the end
    summary (e.g. a domain-specific tracking error); exceptions are reported,
    not raised."""
    from .backends import BACKENDS
    from .backends import DEFAULT as DEFAULT_BACKEND

    p = subparsers.add_parser("run", help="run a co-simulation scenario (TOML) or SSP archive",
                              description="Run a co-simulation scenario and write a run directory.")
    p.add_argument("scenario", help="scenario file (.toml) or SSP archive (.ssp)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario value: INST.PARAM=V, INST.rate=HZ, seed=N, stop=S, "
                        "connections[INST.INPUT].delay=S (repeatable; V is a TOML value)")
    p.add_argument("--out", default=None, help="run directory (default runs/<name>-<timestamp>)")
    p.add_argument("--backend", choices=tuple(BACKENDS), default=DEFAULT_BACKEND,
                   help="; ".join(f"{n}: {c.HELP}" + (" (default)" if n == DEFAULT_BACKEND else "")
                                  for n, c in BACKENDS.items()))
    p.add_argument("--executor", choices=EXECUTORS, default="auto",
                   help="how the schedule runs (same results): auto (default: the C executor where "
                        "every instance can be driven from C, else compiled), compiled (Python "
                        "points), reference (the reference loop and every reference path)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--force", action="store_true",
                   help="--out holds an earlier run: delete it first (default: refuse)")
    p.set_defaults(func=lambda args: cmd_run(args, summary_hook))

    q = subparsers.add_parser("info", help="an FMU's variables (causality, unit, start), or how a run "
                              "folder's run ended (or that it runs, or died)")
    q.add_argument("fmu", help="path to an .fmu file or a run directory")
    q.set_defaults(func=cmd_info)


def cmd_run(args, summary_hook: Callable | None = None) -> int:
    from .overrides import parse_set_args
    from .problems import ScenarioError
    from .scheduler import run_scenario, summary_text
    from .signals import RunInterrupted

    try:
        overrides = parse_set_args(args.overrides)
        executor = getattr(args, "executor", "auto")
        options = RunOptions.reference() if executor == "reference" else RunOptions(executor=executor)
        res = run_scenario(args.scenario, overrides=overrides, out_dir=args.out, backend=args.backend,
                           progress=not args.quiet, force=getattr(args, "force", False), options=options)
    except ScenarioError as e:
        e.report(sys.stderr)
        return 2
    except RunInterrupted as e:   # the run directory is finished: the summary as for any ending
        res = e.result
        print(file=sys.stderr)
    except KeyboardInterrupt as e:   # before the run started (while loading the scenario)
        code = getattr(e, "exit_code", 130)
        print(f"\n{'terminated' if code == 143 else 'interrupted'}; nothing was run.", file=sys.stderr)
        return code
    extra = None
    if summary_hook is not None:
        try:
            extra = summary_hook(res)
        except Exception as e:  # noqa: BLE001 - the summary must not hide the run's status
            extra = f"(summary hook failed: {e!r})"
    print(summary_text(res, extra))
    return res.exit_code


def cmd_info(args) -> int:
    from .fmuinfo import read_fmu_info

    path = Path(args.fmu)
    if path.is_dir():
        return _info_run(path)
    if not path.exists():
        print(f"error: {path}: no such file; fix: check the path (build the FMU first)",
              file=sys.stderr)
        return 2
    try:
        info = read_fmu_info(path)
    except Exception as e:  # noqa: BLE001
        print(f"error: {path}: cannot read the FMU: {e}", file=sys.stderr)
        return 2
    from fmpy import read_model_description

    md = read_model_description(str(path), validate=False)
    print(f"{info.model_name}  (FMI {info.fmi_version} co-simulation, {info.generation_tool or 'unknown tool'})")
    print(f"  file: {info.path}")
    print(f"  guid: {info.guid}")
    if md.description:
        print(f"  description: {md.description}")
    if md.author or md.version:
        print(f"  author: {md.author or '-'}  version: {md.version or '-'}")
    print(f"  pythonfmu: {'yes' if info.is_pythonfmu else 'no'}  "
          f"variable step: {'yes' if info.can_handle_variable_step else 'no'}  "
          f"step semantics: {info.step_semantics}")
    for line in info.unsupported:
        print(f"  not supported: {line}")
    rows = [("name", "causality", "variability", "type", "unit", "start", "description")]
    order = {"parameter": 0, "calculatedParameter": 1, "input": 2, "output": 3, "local": 4, "independent": 5}
    for v in sorted(info.variables.values(), key=lambda v: (order.get(v.causality, 9), v.vr)):
        rows.append((v.name, v.causality or "", v.variability or "", v.type or "", v.unit or "",
                     "" if v.start is None else str(v.start), v.description or ""))
    widths = [max(len(r[i]) for r in rows) for i in range(6)]
    for k, r in enumerate(rows):
        print("  " + "  ".join(r[i].ljust(widths[i]) for i in range(6)) + "  " + r[6])
        if k == 0:
            print("  " + "  ".join("-" * w for w in widths) + "  " + "-" * 11)
    return 0


def _info_run(path: Path) -> int:
    from .runfolder import LEFTOVERS, describe_run, leftovers_only

    if not (path / "run.json").is_file() and leftovers_only(path):
        print(f"run folder {path}\n  status: EMPTY: a run was killed while it started (it left only "
              f"{', '.join(n for n in LEFTOVERS if (path / n).exists())}); nothing was recorded; "
              f"`run --out {path}` reuses it")
        return 0
    if not (path / "run.json").is_file():
        print(f"error: {path}: a folder without run.json; fix: give an .fmu file or a run directory",
              file=sys.stderr)
        return 2
    try:
        lines = describe_run(path)
    except ValueError as e:
        print(f"error: {path / 'run.json'}: not JSON ({e}); the run folder is damaged", file=sys.stderr)
        return 2
    print("\n".join(lines))
    return 0


def main(argv=None) -> int:
    from .signals import command_signals

    command_signals()   # first: SIGINT / SIGTERM set a flag while the command starts (signals.py)
    from .toplevel import guarded_main

    def run() -> int:
        parser = argparse.ArgumentParser(prog="python -m orchestrator",
                                         description="Generic multirate FMI co-simulation orchestrator")
        sub = parser.add_subparsers(dest="command", required=True)
        add_run_subcommands(sub)
        args = parser.parse_args(argv)
        return args.func(args)

    return guarded_main(run, prog="orchestrator")


if __name__ == "__main__":
    sys.exit(main())
