"""Packaging a user can trust: the version in one place, the optional
dependencies as extras with a one-line error naming the extra, the Student-t quantile without
scipy, and `pip install .` into a bare venv running a shipped scenario with no extra.

The bare venv gets the checkout's wheel (built with ``--no-deps --no-build-isolation --no-index``:
offline, with this interpreter's setuptools) installed with ``--no-deps`` and, as its only other packages, the
core dependencies of pyproject.toml (fmpy, pythonfmu, numpy and what they require), linked from
this interpreter's site-packages into one folder named by a path file: matplotlib, dask, optuna,
scipy, orjson, pandas are not importable there (checked).
"""
from __future__ import annotations

import importlib.metadata as im
import os
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

import quadfmu
from quadfmu import cli
from quadfmu.extras import MissingExtra, require
from quadfmu.stats import t_quantile

REPO = next(p for p in Path(__file__).resolve().parents if (p / "pyproject.toml").is_file())   # the checkout
OPTIONAL = ("matplotlib", "dask", "optuna", "cmaes", "scipy", "orjson", "pandas", "xarray", "pyarrow")


def _pyproject() -> dict:
    return tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))


def test_version_is_the_distributions_and_the_cli_prints_it(capsys):
    assert quadfmu.__version__ == _pyproject()["project"]["version"] == im.version("quadfmu")
    with pytest.raises(SystemExit) as e:
        cli.build_parser().parse_args(["--version"])
    assert e.value.code == 0
    assert capsys.readouterr().out.strip() == f"quadfmu {quadfmu.__version__}"


def test_package_files_license_changelog_typed():
    assert (REPO / "LICENSE").read_text().startswith("MIT License")
    assert _pyproject()["project"]["license"] == {"text": "MIT"}
    text = (REPO / "CHANGELOG.md").read_text(encoding="utf-8")
    assert "## [Unreleased]" in text and "keepachangelog.com" in text
    assert (REPO / "quadfmu" / "py.typed").is_file()
    # the package's attributes are listed although the API is imported lazily
    assert {"simulate", "load", "run_sweep", "Run", "SweepResult", "__version__"} <= set(dir(quadfmu))


def test_core_dependencies_hold_no_optional_package():
    proj = _pyproject()["project"]
    core = {re.match(r"[A-Za-z0-9_.-]+", d).group(0).lower() for d in proj["dependencies"]}
    assert core == {"fmpy", "pythonfmu", "numpy", "tqdm"}
    extras = proj["optional-dependencies"]
    for extra in ("plot", "sweep", "tune", "export", "notebook", "test"):
        assert extra in extras
    assert "quadfmu[all]" in extras["test"]       # make test installs every extra


@pytest.mark.parametrize("nu, expected", [(1, 12.706204736174694), (2, 4.302652729749462),
                                          (3, 3.1824463052837078), (9, 2.262157162798205),
                                          (30, 2.0422724563012378), (1000, 1.9623390808264083)])
def test_t_quantile_table(nu, expected):
    """scipy.stats.t.ppf(0.975, nu) as scipy 1.17.1 prints it (the values a 95 % interval uses)."""
    assert t_quantile(0.975, nu) == pytest.approx(expected, rel=1e-12)


def test_t_quantile_against_scipy():
    stats = pytest.importorskip("scipy.stats")
    for nu in (*range(1, 13), 20, 31, 57, 150):
        for p in (0.5, 0.6, 0.9, 0.95, 0.975, 0.995, 0.9995, 0.025):
            assert t_quantile(p, nu) == pytest.approx(float(stats.t.ppf(p, nu)), rel=1e-11, abs=1e-14), (p, nu)
    with pytest.raises(ValueError):
        t_quantile(1.0, 3)
    with pytest.raises(ValueError):
        t_quantile(0.9, 2.5)


def test_missing_extra_is_one_line_naming_the_extra(monkeypatch, capsys, tmp_path):
    for name in ("dask", "dask.distributed", "distributed"):   # import -> ImportError, even if imported before
        monkeypatch.setitem(sys.modules, name, None)
    with pytest.raises(MissingExtra, match=r"pip install 'quadfmu\[sweep\]'"):
        require("dask.distributed", "sweep", "quadfmu sweep")
    code = cli.main(["sweep", str(REPO / "scenarios" / "sweeps" / "latency_study.toml"),
                     "--out", str(tmp_path / "sw")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert err[0].startswith("error: quadfmu sweep needs dask[distributed]") and "quadfmu[sweep]" in err[0]
    assert not (tmp_path / "sw").exists()       # nothing was started


def _core_closure() -> set[str]:
    """The distributions the core dependencies need (names, lower case), markers evaluated."""
    from packaging.requirements import Requirement

    todo = [Requirement(d).name for d in _pyproject()["project"]["dependencies"]]
    seen: set[str] = set()
    while todo:
        name = todo.pop().lower().replace("_", "-")
        if name in seen:
            continue
        seen.add(name)
        for r in im.requires(name) or []:
            req = Requirement(r)
            if req.marker is None or req.marker.evaluate({"extra": ""}):
                todo.append(req.name)
    return seen


def _link_core(dest: Path) -> None:
    dest.mkdir()
    for name in _core_closure():
        dist = im.distribution(name)
        base = Path(dist.locate_file(""))
        for top in {Path(str(f)).parts[0] for f in dist.files or [] if not str(f).startswith("..")}:
            if not (dest / top).exists() and (base / top).exists():
                (dest / top).symlink_to(base / top)


@pytest.mark.skipif(shutil.which(os.environ.get("CC", "cc")) is None, reason="needs a C compiler")
def test_bare_install_runs_a_shipped_scenario(tmp_path, fmu_dir):
    src = tmp_path / "src"
    src.mkdir()
    for f in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy2(REPO / f, src / f)
    packages = [p for p in _pyproject()["tool"]["setuptools"]["packages"]["find"]["include"] if "." not in p]
    for pkg in packages:
        shutil.copytree(REPO / pkg, src / pkg, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info"))
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    py = venv / "bin" / "python"
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation",
                        "--no-index", "-w", str(tmp_path / "wheels"), str(src)], capture_output=True, text=True, cwd=src)
    assert r.returncode == 0, r.stderr
    (wheel,) = (tmp_path / "wheels").glob("quadfmu-*.whl")
    r = subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install", "-q", "--no-deps",
                        "--no-index", str(wheel)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    site = Path(subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                               capture_output=True, text=True, check=True).stdout.strip())
    _link_core(tmp_path / "core")
    (site / "zz_core.pth").write_text(str(tmp_path / "core") + "\n")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    probe = ("import importlib.util as u, json; "
             f"print(json.dumps([m for m in {OPTIONAL!r} if u.find_spec(m)]))")
    found = subprocess.run([str(py), "-c", probe], capture_output=True, text=True, env=env, cwd=tmp_path)
    assert found.stdout.strip() == "[]", (found.stdout, found.stderr)     # a bare environment

    quad = venv / "bin" / "quadfmu"
    out = tmp_path / "run"
    r = subprocess.run([str(quad), "run", str(REPO / "scenarios" / "hover.toml"), "--set", "stop=1.0",
                        "--out", str(out), "--quiet"], capture_output=True, text=True, env=env, cwd=REPO)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "COMPLETED" in r.stdout and "tracking:" in r.stdout
    assert (out / "plant.csv").read_text().count("\n") == 202      # header + t = 0, 0.005, ..., 1.0 (200 Hz)
    r = subprocess.run([str(quad), "plot", str(out)], capture_output=True, text=True, env=env, cwd=tmp_path)
    assert r.returncode == 2 and "pip install 'quadfmu[plot]'" in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr
