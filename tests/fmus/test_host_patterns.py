"""The pythonfmu FMUs under every host pattern, each case in a fresh process.

Driven by tests/host_patterns.py (fmpy and numpy only): simulate_fmu three times; every
ordered pair of different FMUs one after the other (one sequence through all 56 pairs,
an Eulerian circuit of the complete directed graph, in two processes); two instances
alive at once from two extraction folders, one folder deleted while the other instance
runs; 1000 instantiate/free cycles of one loaded binary with the RSS growth per cycle bounded; fmi2Reset;
errors with logging off and on; the step-size, communication-point, GUID and fmuType
rules; the same FMUs in a Python 3.12 and a 3.13 host; the C host with the build's
Python prefix hidden.  Every built pythonfmu FMU is covered (found from fmus/*_fmu.py).
"""
from __future__ import annotations

import fcntl
import glob
import json
import os
import shutil
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import pytest

from interop_support import DT, SCRIPTS, compile_c_host, fmu_path, input_rows, variables, write_spec

DRIVER = Path(__file__).parents[1] / "host_patterns.py"
CYCLES, WARMUP = 1000, 500
MAX_GROWTH_PER_CYCLE = 2048   # bytes of RSS per life cycle (a leaking plant instance grows it by ~13 KiB)

# one error per FMU: (parameter | input, name, value); a new FMU needs an entry
BAD = {
    "QuadrotorPlant": ("parameter", "mass", -1.0),
    "SMC": ("parameter", "mass_hat", -1.0),
    "MRAC": ("parameter", "mass_hat", -1.0),
    "ASMC": ("parameter", "mass_hat", -1.0),
    "PID": ("parameter", "mass_hat", -1.0),
    "Sensor": ("input", "theta", float("nan")),
    "Faults": ("parameter", "fault1_efficiency", 2.0),
    "Trajectory": ("parameter", "trajectory", 99),
}


def drive(python: str, case: str, spec: dict, tmp_path: Path, timeout: float = 300) -> list[dict]:
    """One case in a fresh process: its JSON lines (asserts a clean exit)."""
    tmp = tmp_path / f"x-{case}"
    tmp.mkdir(exist_ok=True)
    spec_file = tmp_path / f"{case}.json"
    spec_file.write_text(json.dumps(dict(spec, tmp=str(tmp))))
    res = subprocess.run([python, str(DRIVER), case, str(spec_file)], capture_output=True, text=True,
                         timeout=timeout, cwd=str(tmp_path))
    lines = [json.loads(line) for line in res.stdout.splitlines() if line.startswith("{")]
    assert res.returncode == 0 and lines and lines[-1] == {"done": True}, \
        f"{case} died (rc {res.returncode}) after {lines[-3:]}\nstderr: {res.stderr[-3000:]}"
    return lines[:-1]


def all_fmus(fmu_dir) -> list[Path]:
    return [fmu_path(fmu_dir, s) for s in SCRIPTS]


def rows_of(fmu: Path, nsteps: int = 12) -> list[list[float]]:
    from fmpy import read_model_description

    md = read_model_description(str(fmu))
    return input_rows(md, variables(md)[1], nsteps)


def eulerian_circuit(n: int) -> list[int]:
    """A closed walk through every ordered pair (i, j), i != j, exactly once (Hierholzer)."""
    out = {u: [v for v in range(n) if v != u] for u in range(n)}
    stack, walk = [0], []
    while stack:
        u = stack[-1]
        if out[u]:
            stack.append(out[u].pop())
        else:
            walk.append(stack.pop())
    return walk[::-1]


def test_eulerian_circuit_covers_every_ordered_pair_once():
    walk = eulerian_circuit(8)
    pairs = list(zip(walk, walk[1:]))
    assert len(pairs) == 56 and set(pairs) == {(i, j) for i in range(8) for j in range(8) if i != j}


# -- fmpy.simulate_fmu ------------------------------------------------------------------------
@pytest.mark.parametrize("script", SCRIPTS)
def test_simulate_fmu_three_times(fmu_dir, tmp_path, script):
    fmu = str(fmu_path(fmu_dir, script))
    calls = drive(sys.executable, "simulate", {"fmus": [fmu] * 3}, tmp_path)
    assert [c.get("error") for c in calls] == [None] * 3, calls
    assert len({c["sha256"] for c in calls}) == 1, f"{fmu}: the three runs differ"


@pytest.mark.parametrize("half", [0, 1])
def test_every_ordered_pair_of_fmus_one_after_the_other(fmu_dir, tmp_path, half):
    fmus = [str(p) for p in all_fmus(fmu_dir)]
    walk = [fmus[i] for i in eulerian_circuit(len(fmus))]
    mid = len(walk) // 2
    seq = walk[:mid + 1] if half == 0 else walk[mid:]
    calls = drive(sys.executable, "simulate", {"fmus": seq}, tmp_path)
    errors = [(i, c["fmu"], c["error"]) for i, c in enumerate(calls) if "error" in c]
    assert not errors, f"failed after the previous FMU in the sequence: {errors}"
    by_fmu = defaultdict(set)
    for c in calls:
        by_fmu[c["fmu"]].add(c["sha256"])
    assert all(len(h) == 1 for h in by_fmu.values()), \
        f"an FMU's result depends on the FMU run before it: {dict(by_fmu)}"


# -- low-level patterns ---------------------------------------------------------------------
@pytest.mark.parametrize("script", SCRIPTS)
def test_two_instances_from_two_folders_alive_at_once(fmu_dir, tmp_path, script):
    fmu = fmu_path(fmu_dir, script)
    (out,) = drive(sys.executable, "two_alive", {"fmu": str(fmu), "rows": rows_of(fmu), "dt": DT}, tmp_path)
    assert out["instantiated"], out["messages"]
    assert out["first"] == out["first_ref"], f"{fmu.name}: the first instance differs from a lone one"
    assert out["second"] == out["alone"], \
        f"{fmu.name}: the second instance differs (after the first one's folder was deleted)"


@pytest.mark.parametrize("script", SCRIPTS)
def test_instantiate_free_cycles_keep_memory_flat(fmu_dir, tmp_path, script):
    fmu = fmu_path(fmu_dir, script)
    (out,) = drive(sys.executable, "cycles", {"fmu": str(fmu), "cycles": CYCLES, "warmup": WARMUP}, tmp_path)
    assert out["failures"] == 0, out["messages"]
    growth = (out["rss1_kib"] - out["rss0_kib"]) * 1024 / out["cycles"]
    assert growth < MAX_GROWTH_PER_CYCLE, f"{fmu.name}: RSS grows {growth:.0f} bytes per cycle"


def _checks(lines, check):
    return [x for x in lines if x.get("check") == check]


def _text(messages) -> str:
    return "\n".join(m for _, m in messages)


TIME_RULES = [  # (label, statuses of the calls, words of the message)
    ("zero step", [3], "communication step size"),
    ("negative step", [3], "communication step size"),
    ("nan step", [3], "communication step size"),
    ("backwards", [0, 0, 3], "goes backwards"),
    ("jump", [0, 3], "jumps ahead"),
    ("start time", [3], "jumps ahead"),
    ("exact", [0] * 10, None),
]


def test_bad_input_table_covers_every_fmu(fmu_dir):
    missing = sorted({fmu_path(fmu_dir, s).stem for s in SCRIPTS} - set(BAD))
    assert not missing, f"add a bad parameter or input for {missing} to BAD in {__file__}"


@pytest.mark.parametrize("script", SCRIPTS)
def test_calling_rules(fmu_dir, tmp_path, script):
    """fmi2Reset then a second run identical; a bad parameter or input is fmi2Error with
    logging off and on (and every later doStep too); step size <= 0, a communication point
    going backwards or jumping ahead, a wrong GUID and a Model Exchange request are refused
    with a message; restoring an earlier FMU state may go back in time."""
    fmu = fmu_path(fmu_dir, script)
    name = fmu.stem
    kind, var, value = BAD[name]
    spec = {"fmu": str(fmu), "rows": rows_of(fmu), "dt": DT, "bad": {"kind": kind, "name": var, "value": value}}
    lines = drive(sys.executable, "rules", spec, tmp_path)

    (r,) = _checks(lines, "reset")
    assert r["reset_status"] == 0 and r["same"] and r["steps"] > 0, r

    off, on = _checks(lines, "bad")
    call = "fmi2ExitInitializationMode" if kind == "parameter" else "fmi2DoStep"
    for r in (off, on):
        logging = "on" if r["logging_on"] else "off"
        assert r["status"] == 3, f"{call} with a bad {kind} {var} returned {r['status']} (logging {logging})"
        assert r["later_step"] == 3, f"a later fmi2DoStep returned {r['later_step']} (logging {logging})"
        assert var in _text(r["messages"]), r["messages"]   # errors reach the host's logger always
    assert all(s in (3, 4) for s, _ in off["messages"]), off["messages"]

    for label, statuses, words in TIME_RULES:
        (r,) = [x for x in _checks(lines, "time") if x["label"] == label]
        assert r["statuses"] == statuses, (label, r)
        if words:
            assert words in _text(r["messages"]), (label, r["messages"])

    (r,) = _checks(lines, "state")
    assert r["same"] and set(r["statuses"]) == {0}, r

    (guid,), (me,), (cs,) = _checks(lines, "guid"), _checks(lines, "fmutype"), _checks(lines, "cosim")
    assert not guid["instantiated"] and "does not match" in _text(guid["messages"]), guid
    assert not me["instantiated"] and "co-simulation only" in _text(me["messages"]), me
    assert cs["instantiated"], cs


# -- other Python versions as the host ----------------------------------------------------------
def _host_venv(version: str) -> str:
    """build/host-venvs/<version>: a venv of pyenv's Python <version> with fmpy and numpy (cached)."""
    found = sorted(glob.glob(os.path.expanduser(f"~/.pyenv/versions/{version}.*/bin/python{version}")))
    if not found:
        pytest.skip(f"no pyenv Python {version} on this machine (~/.pyenv/versions/{version}.*)")
    from importlib.metadata import version as dist_version

    root = Path(__file__).resolve().parents[2] / "build" / "host-venvs"
    root.mkdir(parents=True, exist_ok=True)
    venv = root / version
    python = venv / "bin" / "python"
    stamp = venv / ".ready"
    with open(root / f".{version}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not stamp.exists():
            shutil.rmtree(venv, ignore_errors=True)
            subprocess.run([found[-1], "-m", "venv", str(venv)], check=True, capture_output=True)
            pins = [f"fmpy=={dist_version('fmpy')}", f"numpy=={dist_version('numpy')}"]
            res = subprocess.run([str(python), "-m", "pip", "install", "-q", *pins], capture_output=True,
                                 text=True, timeout=900)
            assert res.returncode == 0, f"pip install {pins} for Python {version} failed:\n{res.stderr[-2000:]}"
            stamp.touch()
    return str(python)


@pytest.mark.parametrize("version", ["3.12", "3.13"])
def test_same_results_in_a_python_3_12_and_3_13_host(fmu_dir, tmp_path, version):
    python = _host_venv(version)
    fmus = [str(p) for p in all_fmus(fmu_dir)]
    here = drive(sys.executable, "simulate", {"fmus": fmus}, tmp_path)
    there = drive(python, "simulate", {"fmus": fmus}, tmp_path)
    for a, b in zip(here, there):
        assert "error" not in b, f"Python {version} host: {b}"
        assert a == b, f"{a['fmu']}: Python {version} host differs from Python {sys.version.split()[0]}"


# -- the C host without the build's Python -------------------------------------------------------
def test_c_host_without_the_builds_python_gets_null_and_a_message(fmu_dir, tmp_path):
    """As on a machine without the build's Python: sys.base_prefix (the standard library and the
    build's libpython) hidden by a tmpfs in a private mount namespace.  fmi2Instantiate returns
    NULL with a message naming what is missing; the host process lives on (exit code 2 is the C
    host's 'fmi2Instantiate returned NULL')."""
    if os.geteuid() != 0 or shutil.which("unshare") is None:
        pytest.skip("needs root and unshare(1) for a private mount namespace")
    exe = compile_c_host(tmp_path)
    fmu = fmu_path(fmu_dir, "quadrotor_plant_fmu")
    spec = tmp_path / "spec.txt"
    write_spec(fmu, spec)
    folder = tmp_path / "fmu"
    shutil.unpack_archive(str(fmu), str(folder), "zip")
    hidden = sys.base_prefix
    assert not str(folder).startswith(hidden) and not str(exe).startswith(hidden)
    res = subprocess.run(["unshare", "-m", "sh", "-c",
                          f'mount -t tmpfs none "{hidden}" && exec env -i "{exe}" "{folder}" "{spec}"'],
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 2 and "fmi2Instantiate returned NULL" in res.stderr, \
        f"rc {res.returncode}\n{res.stderr[-3000:]}"
    assert "Fatal Python error" not in res.stderr
    assert "quadfmu: cannot load libpython" in res.stderr or (
        "did not start" in res.stderr and f"{hidden}/lib/python" in res.stderr and "does not exist" in res.stderr), \
        res.stderr[-3000:]
