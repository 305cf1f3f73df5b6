"""Behaviour check for refactorings: run every shipped scenario, keep the sha256 of every CSV.

Use it before and after a change that must not change results:

    # 1. at the commit you start from (or the main commit you rebase onto), record a reference
    .venv/bin/python benchmarks/compare_runs.py record /tmp/ref
    # 2. after each step of your change
    .venv/bin/python benchmarks/compare_runs.py check /tmp/ref
    # both flavours: --flavours python native (record and check alike)
    # the engines against each other: record with --executor reference, check with the default

``record DIR`` runs ``scenarios/*.toml`` (or the ``--scenarios`` given) through each backend
(every registered backend by default: fmi, python) into ``DIR/runs/<backend>/<scenario>/`` and writes
``DIR/reference.json``: the sha256 of every CSV and each run's run.json without its
volatile fields.  ``check DIR`` runs the same scenarios into a fresh temporary folder and
compares: every CSV must be byte-identical (its header line compared by the variables' names:
a reference recorded before the header became plain names, ``time [s],x [m]`` against
``time,x``, still compares), and run.json may differ only in wall times,
timestamps, versions, the format name and the FMU files' sha256 and GUID (``VOLATILE``
of orchestrator/runinfo.py; a check with FMU files other than the reference's says so: the FMUs are rebuilt
when their sources change, record the reference again then).  To record the reference of
another commit with this worktree's FMUs and interpreter, run it from a checkout of that
commit with ``PYTHONPATH=<checkout>`` (and ``build`` linked to these FMUs).  Exit 0 when everything
matches, 1 with one line per difference otherwise.  If main lands a deliberate behaviour
change (a new control law, a sensor RNG), record a new reference at that main commit.

Keep the reference outside the repository (it holds the run folders, a few hundred MB).
"""
from __future__ import annotations

import argparse
import hashlib
import json
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from orchestrator.runinfo import stable_info  # noqa: E402
def csv_digest(path: Path) -> str:
    """sha256 of the CSV's variable names (units cut from an earlier header format) and its rows."""
    from orchestrator.results import parse_header

    head, _, body = path.read_bytes().partition(b"\n")
    names = parse_header(head.decode("utf-8"))[0]
    return hashlib.sha256(json.dumps(names).encode() + b"\n" + body).hexdigest()


def _run_json_digest(run_dir: Path) -> str:
    info = json.loads((run_dir / "run.json").read_text())
    return hashlib.sha256(json.dumps(stable_info(info), sort_keys=True).encode()).hexdigest()


def run_all(out: Path, scenarios: list[Path], backends: list[str], flavours: list[str],
            executor: str = "auto") -> dict:
    """Run every scenario through every backend and flavour into ``out``; return {key: {file: digest}}
    (key ``<backend>/<scenario>``, ``<backend>-<flavour>/<scenario>`` for a flavour other than python;
    the native flavours with the fmi backend only: the python backend runs the Python models)."""
    from orchestrator import RunOptions, run_scenario
    from quadfmu.flavours import flavour_overrides

    options = RunOptions.reference() if executor == "reference" else RunOptions(executor=executor)

    table = {}
    runs = [(f, b) for f in flavours for b in backends if f == "python" or b == "fmi"]
    for flavour, backend in runs:
        tag = backend if flavour == "python" else f"{backend}-{flavour}"
        for scn in scenarios:
            d = out / "runs" / tag / scn.stem
            ov = flavour_overrides(scn, {}, flavour)
            res = run_scenario(scn, overrides=ov, out_dir=d, backend=backend, progress=False, force=True,
                               options=options)
            entry = {"status": res.status}
            for f in sorted(d.glob("*.csv")):
                entry[f.name] = csv_digest(f)
            info = json.loads((d / "run.json").read_text())
            entry["run.json"] = _run_json_digest(d)
            entry["fmus"] = {n: i["sha256"] for n, i in info["instances"].items()}
            table[f"{tag}/{scn.stem}"] = entry
            used = (res.info.get("executor") or {}).get("used", "?")
            print(f"{tag:10s} {scn.stem:28s} {res.status:10s} {len(entry) - 3} CSV  ({used})", flush=True)
    return table


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("mode", choices=("record", "check"))
    ap.add_argument("ref", type=Path, help="reference folder (outside the repository)")
    ap.add_argument("--scenarios", nargs="*", type=Path, default=None,
                    help="scenario files (default: scenarios/*.toml)")
    ap.add_argument("--backends", nargs="*", default=None, help="default: every registered backend")
    ap.add_argument("--flavours", nargs="*", default=["python"],
                    help="FMU flavours (python, native, native-fmi3; default python): a native flavour runs "
                         "through the fmi backend only, every instance with a twin swapped as --flavour does")
    ap.add_argument("--executor", default="auto", choices=("auto", "compiled", "reference"),
                    help="how the runs are executed (reference: RunOptions.reference(), every reference "
                         "path): record with one, check with another, e.g. the C executor against the "
                         "reference loop")
    args = ap.parse_args(argv)
    scenarios = args.scenarios or sorted((ROOT / "scenarios").glob("*.toml"))
    if args.backends is None:
        from orchestrator.backends import BACKENDS

        args.backends = list(BACKENDS)
    ref_file = args.ref / "reference.json"
    if args.mode == "record":
        args.ref.mkdir(parents=True, exist_ok=True)
        table = run_all(args.ref, scenarios, args.backends, args.flavours, args.executor)
        ref_file.write_text(json.dumps(table, indent=1, sort_keys=True) + "\n")
        print(f"reference of {len(table)} runs written to {ref_file}")
        return 0
    if not ref_file.is_file():
        print(f"error: {ref_file}: no reference; fix: run `compare_runs.py record {args.ref}` first",
              file=sys.stderr)
        return 2
    ref = json.loads(ref_file.read_text())
    for key, entry in ref.items():   # run.json digests with this version's VOLATILE keys
        if (args.ref / "runs" / key / "run.json").is_file():
            entry["run.json"] = _run_json_digest(args.ref / "runs" / key)
    with tempfile.TemporaryDirectory(prefix="compare_runs-") as tmp:
        now = run_all(Path(tmp), scenarios, args.backends, args.flavours, args.executor)
    bad = []
    fmus_now = {f for e in now.values() for f in e.get("fmus", {}).values()}
    fmus_ref = {f for e in ref.values() for f in e.get("fmus", {}).values()}
    if fmus_now != fmus_ref:
        print("note: the FMU files are not those of the reference (rebuilt from changed sources?); "
              "differences may come from them: record the reference again with these FMUs")
    for key, entry in now.items():
        want = ref.get(key)
        if want is None:
            bad.append(f"{key}: not in the reference")
            continue
        for f in sorted(set(entry) | set(want)):
            if f != "fmus" and entry.get(f) != want.get(f):
                bad.append(f"{key}: {f} differs ({want.get(f)} -> {entry.get(f)})")
    for line in bad:
        print(line)
    print(f"{len(now)} runs compared: " + ("all identical" if not bad else f"{len(bad)} differences"))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
