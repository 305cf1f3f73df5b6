"""The `quadfmu` console command."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from orchestrator.signals import release as _started   # stdlib only: the start-up stays light


def _cmd_build(args) -> int:
    from orchestrator.fmubuild import CompilerMissing
    from quadfmu.build import build_all
    _started()

    try:
        build_all(Path(args.out), force=args.force)
    except CompilerMissing as e:   # the machine's problem, not a bug: one line with the fix
        print(f"quadfmu build: {e}", file=sys.stderr)
        return 2
    return 0


def _cmd_validate(args) -> int:
    from quadfmu.build import validate_all
    _started()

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
    _started()

    return run_demo(Path(args.out))


def _cmd_plot(args) -> int:
    from orchestrator import load_run, load_run_info
    from orchestrator.results import run_units

    from quadfmu.figures import plant_constants, plot_run, plot_variables, run_events, run_title

    _started()

    run_dir = Path(args.rundir)
    if not (run_dir / "run.json").exists():
        print(f"{run_dir}: not a run directory (no run.json); give the folder `quadfmu run` wrote",
              file=sys.stderr)
        return 2
    if args.dpi < 10 or args.dpi > 1200:
        print(f"--dpi {args.dpi}: give 10 to 1200 dots per inch", file=sys.stderr)
        return 2
    from orchestrator.runfolder import run_state

    state = run_state(run_dir)["state"]
    if state in ("running", "dead"):
        print(f"{run_dir}: note: the run {'is still running' if state == 'running' else 'died (its process was killed)'}; "
              "plotting what it has written", file=sys.stderr)
    run = {name: data for name, data in load_run(run_dir).items() if len(data.get("time", ())) > 0}
    if not run:
        print(f"{run_dir}: no recorded data (no instance CSV with a row); nothing to plot",
              file=sys.stderr)
        return 2
    info = load_run_info(run_dir)
    out = Path(args.out) if args.out else run_dir / "plots"
    title, events = run_title(info, run_dir.name), run_events(info, run)
    if args.vars:
        names = [n.strip() for n in args.vars.split(",") if n.strip()]
        try:
            files = [plot_variables(run, names, out / f"variables.{args.format}", title, dpi=args.dpi,
                                    events=events, units=run_units(info))]
        except KeyError as e:
            print(f"--vars: {e.args[0]}", file=sys.stderr)
            return 2
    else:
        files = plot_run(run, out, title=title, fmt=args.format, dpi=args.dpi, events=events,
                         constants=plant_constants(info))
    if not files:
        print(f"{run_dir}: no instance recorded what the plots need (the plant's x y z, the reference's "
              f"x_ref y_ref z_ref, the controller's T1..T4); nothing to plot (--vars INST.VAR,...: "
              f"any recorded variable)", file=sys.stderr)
        return 2
    for f in files:
        print(f"wrote {f}")
    return 0


def _cmd_reproduce(args) -> int:
    from quadfmu.reproduce import reproduce
    _started()

    if args.workers is not None and args.workers < 1:
        print("--workers: must be >= 1", file=sys.stderr)
        return 2
    if args.seeds < 1:
        print(f"--seeds {args.seeds}: must be >= 1", file=sys.stderr)
        return 2
    return reproduce(Path(args.out), seeds=args.seeds, only=args.only, backend=args.backend,
                     sweeps=args.sweeps, flavour=args.flavour, workers=args.workers)


def _cmd_sweep(args) -> int:
    from quadfmu.sweep import sweep_command
    _started()

    return sweep_command(args.sweep, out=args.out, scheduler=args.scheduler, workers=args.workers,
                         keep_runs=args.keep_runs, flavour=args.flavour)


def _cmd_tune(args) -> int:
    from quadfmu.tune import tune_command
    _started()

    return tune_command(args.tuning, trials=args.trials, out=args.out, scheduler=args.scheduler,
                        workers=args.workers, flavour=args.flavour, force=args.force)


def _cmd_export_ssp(args) -> int:
    from quadfmu.ssp import export_command
    _started()

    return export_command(args.scenario, out=args.out, overrides=args.overrides, flavour=args.flavour)


def _cmd_export_fmu(args) -> int:
    from quadfmu.container import export_fmu_command

    return export_fmu_command(args.scenario, out=args.out, overrides=args.overrides, fmi=args.fmi,
                              expose=args.expose, flavour=args.flavour)


def _with_flavour(run):
    """`quadfmu run`: the orchestrator's generic command, with --flavour applied as INST.fmu
    overrides (quadfmu.flavours.flavour_overrides) before it parses them."""
    def cmd(args) -> int:
        import json

        from orchestrator.overrides import parse_set_args
        from orchestrator.problems import ScenarioError

        from quadfmu.flavours import flavour_overrides

        if args.flavour != "python":
            try:
                ov = flavour_overrides(args.scenario, parse_set_args(args.overrides), args.flavour)
            except ScenarioError as e:
                e.report(sys.stderr)
                return 2
            args.overrides = list(args.overrides) + [f"{k}={json.dumps(v)}" for k, v in ov.items()
                                                     if k.endswith(".fmu")]
        return run(args)

    return cmd


def _add_flavour(p, default: str = "python") -> None:
    """``--fmus pythonfmu|native|native-fmi3`` (and the deprecated ``--flavour``): sets
    ``args.flavour`` to the flavour's name (quadfmu.flavours)."""
    from orchestrator.cli import DeprecatedAlias

    from quadfmu.flavours import FLAVOUR_CHOICES, FMUS, FMUS_HELP

    cli_name = {v: k for k, v in FMUS.items()}
    p.add_argument("--fmus", dest="flavour", type=lambda v: FMUS.get(v, v), choices=FLAVOUR_CHOICES,
                   metavar="{" + ",".join(FMUS) + "}", default=default,
                   help=f"{FMUS_HELP}; default {cli_name[default]}")
    p.add_argument("--flavour", dest="flavour", choices=FLAVOUR_CHOICES, action=DeprecatedAlias,
                   new="--fmus", aliases=cli_name, help="deprecated: --fmus (python: pythonfmu)")


def _tracking_summary(result) -> str | None:
    """The quadrotor-specific sentence of `quadfmu run`'s summary."""
    from quadfmu.analysis import streamed_summary_line, summary_line

    try:   # the CSVs read in chunks: a long run's summary costs what a short one's costs
        if result.data is not None:
            return summary_line(result.load()) or None
        return streamed_summary_line(result.out_dir) or None
    except Exception:  # noqa: BLE001 - a summary must never hide the run's own status
        return None


def _add_plot(sub) -> None:
    p = sub.add_parser("plot", help="standard figures of a run directory (PNG, SVG or PDF)")
    p.add_argument("rundir", help="a folder written by `quadfmu run`")
    p.add_argument("--out", default=None, help="output folder (default RUNDIR/plots)")
    p.add_argument("--vars", default=None, metavar="INST.VAR,...",
                   help="instead of the standard figures: these recorded variables, one panel each")
    p.add_argument("--format", choices=("png", "svg", "pdf"), default="png", help="default png")
    p.add_argument("--dpi", type=int, default=90, help="resolution of a PNG (default 90)")
    p.set_defaults(func=_cmd_plot)


def _add_tune(sub) -> None:
    p = sub.add_parser("tune", help="find a controller's gains with Optuna, each trial's runs on Dask")
    p.add_argument("tuning", help="a tuning file (TOML), e.g. scenarios/tuning/asmc.toml")
    p.add_argument("--trials", type=int, default=None, help="finished trials the study should hold (default: the file's)")
    p.add_argument("--scheduler", default=None, help="address of a running Dask scheduler "
                                                    "(default: a local cluster)")
    p.add_argument("--workers", type=int, default=None, help="local worker processes (default: one per core)")
    p.add_argument("--out", default=None, help="output folder (default out/tune/NAME); rerun to resume")
    p.add_argument("--force", action="store_true", help="replace an earlier study in DIR (another tuning "
                   "file's, or this one's to start over) instead of resuming it")
    _add_flavour(p, default="native")
    p.set_defaults(func=_cmd_tune)


def _add_export_fmu(sub) -> None:
    p = sub.add_parser("export-fmu", help="a scenario as one co-simulation FMU (its FMUs inside, its schedule, "
                       "links and seeds run in C): the closed loop in any FMI tool")
    p.add_argument("scenario", help="scenario file (.toml)")
    p.add_argument("-o", "--out", default=None, help="FMU to write (default NAME.fmu)")
    p.add_argument("--fmi", type=int, choices=(2, 3), default=2, help="the container's FMI version (default 2)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario value before exporting (as for run)")
    p.add_argument("--expose", action="append", default=[], metavar="INST.IN,...",
                   help="inner inputs no connection feeds, made inputs of the container")
    _add_flavour(p, default="native")
    p.set_defaults(func=_cmd_export_fmu)


def build_parser() -> argparse.ArgumentParser:
    from orchestrator.cli import add_engine_option

    from quadfmu.build import DEFAULT_OUT

    from quadfmu import __version__

    parser = argparse.ArgumentParser(prog="quadfmu", description=__doc__)
    parser.add_argument("--version", action="version", version=f"quadfmu {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("build", help="build every FMU into build/fmus/ (only what changed)")
    p.add_argument("--out", default=str(DEFAULT_OUT), help="output folder (default build/fmus)")
    p.add_argument("--force", action="store_true", help="rebuild even if the sources are unchanged")
    p.set_defaults(func=_cmd_build)

    p = sub.add_parser("validate", help="fmpy.validation on every built FMU (exit 1 on any problem)")
    p.add_argument("--out", default=str(DEFAULT_OUT), help="folder with the FMUs (default build/fmus)")
    p.set_defaults(func=_cmd_validate)

    p = sub.add_parser("demo", help="the main job: a closed-loop run with plots")
    p.add_argument("--out", default="out/demo", help="output folder")
    p.set_defaults(func=_cmd_demo)

    _add_plot(sub)

    p = sub.add_parser("reproduce", help="rerun the paper's experiments and write report.md")
    p.add_argument("--out", default="out/reproduce", help="output folder (default out/reproduce)")
    from quadfmu.reproduce import DEFAULT_SEEDS, EXPERIMENTS   # the registry's names, in report order

    p.add_argument("--seeds", type=int, default=DEFAULT_SEEDS,
                   help=f"noise seeds per experiment (mean and 95 %% interval; default {DEFAULT_SEEDS})")

    p.add_argument("--only", default=None, help="run only the experiments whose names contain one of these comma-separated texts "
                        f"({', '.join(EXPERIMENTS)})")
    add_engine_option(p)
    p.add_argument("--sweeps", action="store_true",
                   help="also run scenarios/sweeps/ (latency, attitude rate; ~5 min on 2 cores) as the last section")
    p.add_argument("--workers", type=int, default=None,
                   help="processes the experiments run on (default: one per core)")
    _add_flavour(p, default="native")
    p.set_defaults(func=_cmd_reproduce)

    p = sub.add_parser("sweep", help="a parameter sweep on Dask: DIR/results.csv, summary.md, plots")
    p.add_argument("sweep", help="a sweep file (TOML), e.g. scenarios/sweeps/latency_study.toml")
    p.add_argument("--scheduler", default=None, help="address of a running Dask scheduler "
                   "(default: a local cluster of worker processes, started and stopped here)")
    p.add_argument("--workers", type=int, default=None, help="local worker processes (default: one per core)")
    p.add_argument("--out", default=None, help="output folder (default out/sweeps/NAME); rerun to resume")
    p.add_argument("--keep-runs", action="store_true", help="keep every run's directory in DIR/runs/")
    _add_flavour(p)
    p.set_defaults(func=_cmd_sweep)

    _add_tune(sub)

    p = sub.add_parser("export-ssp", help="a scenario as an SSP 1.0 archive (FMUs inside; libcosim loads it, "
                       "`quadfmu run system.ssp` runs it)")
    p.add_argument("scenario", help="scenario file (.toml)")
    p.add_argument("-o", "--out", default=None, help="archive to write (default NAME.ssp)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario value before exporting (as for run)")
    _add_flavour(p, default="native")   # portable: other tools cannot run the pythonfmu FMUs
    p.set_defaults(func=_cmd_export_ssp)

    _add_export_fmu(sub)

    try:  # the orchestrator's generic commands (run, info, export)
        from orchestrator.cli import add_run_subcommands
    except ImportError:
        pass
    else:
        add_run_subcommands(sub, summary_hook=_tracking_summary)
        run = sub.choices["run"]
        _add_flavour(run)
        run.set_defaults(func=_with_flavour(run.get_default("func")))
    return parser


# the optional packages each command needs (pyproject.toml's extras): checked before it starts
_NEEDS = {
    "plot": [("matplotlib", "plot")],
    "demo": [("matplotlib", "plot")],
    "reproduce": [("matplotlib", "plot")],
    "sweep": [("dask.distributed", "sweep"), ("matplotlib", "plot")],
    "tune": [("optuna", "tune"), ("cmaes", "tune"), ("dask.distributed", "sweep"), ("matplotlib", "plot")],
}


def _check_extras(args) -> None:
    from quadfmu.extras import require

    needs = list(_NEEDS.get(args.command, ()))
    if args.command == "reproduce" and getattr(args, "sweeps", False):
        needs.append(("dask.distributed", "sweep"))
    if args.command == "export":
        needs += {"mat": [("scipy.io", "export")], "parquet": [("pyarrow.parquet", "export")]}.get(args.format, [])
    for module, extra in needs:
        require(module, extra, f"quadfmu {args.command}")


def main(argv: list[str] | None = None) -> int:
    """The console command. Its first statement makes SIGINT / SIGTERM set a flag (before any
    heavy import: orchestrator.signals); each long command calls ``_started`` (``release``) once
    its imports are done, ``run`` keeps the flag for the run to adopt."""
    from orchestrator.signals import command_signals

    command_signals()
    from orchestrator.toplevel import guarded_main

    from quadfmu.extras import MissingExtra

    def run() -> int:
        args = build_parser().parse_args(argv)
        try:
            _check_extras(args)
            return args.func(args)
        except MissingExtra as e:
            print(f"error: {e}", file=sys.stderr)
            return 2

    return guarded_main(run, prog="quadfmu")


if __name__ == "__main__":
    sys.exit(main())
