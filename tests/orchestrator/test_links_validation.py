"""Bad link-model input: one line naming the connection and the key with the fix, exit 2,
no run folder; the same through ``--set``."""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import pytest

from orchestrator import ScenarioError, load_scenario
from orchestrator.cli import add_run_subcommands
from orchestrator_support import generic_fmus, write_scenario

BASE = """stop = 1.0

[instances.src]
fmu = "{ClockSource}"
rate = 250

[instances.sink]
fmu = "{StampSink}"
rate = 1000

[instances.c]
fmu = "{ClockConsumer}"
rate = 100

[instances.t]
fmu = "{TypedIO}"
rate = 100

[[connections]]
from = "src.time"
to = "sink.u"
delay = 0.002
"""


@pytest.fixture(scope="module")
def fmus():
    return generic_fmus()


def text(fmus, extra):
    return BASE.format(**{k: str(v) for k, v in fmus.items()}) + extra


def problems(fmus, tmp_path, extra, overrides=None):
    path = write_scenario(tmp_path, text(fmus, extra))
    with pytest.raises(ScenarioError) as ei:
        load_scenario(path, overrides)
    for line in ei.value.problems:
        assert "\n" not in line and "fix:" in line
    return ei.value.problems


CASES = [  # (keys added to connections[0], the key named, a word of the fix)
    ("loss = 1.5", "connections[0].loss", "probability in [0, 1]"),
    ("loss = -0.1", "connections[0].loss", "probability in [0, 1]"),
    ("spike_p = 2\nspike_delay = 0.1", "connections[0].spike_p", "probability"),
    ('loss_model = "gilbert-elliott"\np_gb = 1.2', "connections[0].p_gb", "probability"),
    ('loss_model = "gilbert-elliott"\nloss_bad = nan', "connections[0].loss_bad", "probability"),
    ("p_bg = 0.5", "connections[0].p_bg", 'loss_model = "gilbert-elliott"'),
    ('loss_model = "gilbert-elliott"\nloss = 0.1', "connections[0].loss", "loss_good / loss_bad"),
    ('loss_model = "burst"', "connections[0].loss_model", "bernoulli, gilbert-elliott"),
    ('delay_dist = "normal"\ndelay_mean = -0.01\ndelay_std = 0.001', "connections[0].delay_mean", ">= 0"),
    ('delay_dist = "normal"\ndelay_mean = 0.01\ndelay_std = inf', "connections[0].delay_std", ">= 0"),
    ('delay_dist = "normal"\ndelay_mean = 0.01', "connections[0].delay_std", "add delay_std"),
    ('delay_dist = "lognormal"\ndelay_median = 0.0\ndelay_sigma = 0.5', "connections[0].delay_median", "> 0"),
    ('delay_dist = "lognormal"\ndelay_median = 0.004\ndelay_sigma = -1', "connections[0].delay_sigma", ">= 0"),
    ('delay_dist = "gamma"', "connections[0].delay_dist", "normal, lognormal, trace"),
    ("delay_std = 0.001", "connections[0].delay_std", 'delay_dist = "normal"'),
    ("spike_p = 0.1", "connections[0].spike_p", "spike_delay"),
    ("spike_p = 0.1\nspike_delay = -1", "connections[0].spike_delay", ">= 0"),
    ("spike_p = 0.1\nspike_delay = 0.1\nspike_len = 0.5", "connections[0].spike_len", ">= 1"),
    ('order = "newest"', "connections[0].order", "latest, fifo"),
    ("jitter = -0.001", "connections[0].jitter", ">= 0"),
    ("jitter = nan", "connections[0].jitter", "number"),
    ('age_to = "nosuch.age"', "connections[0].age_to", "use one of src, sink"),
    ('age_to = "sink.nosuch"', "connections[0].age_to", "Real input of sink: u, age"),
    ('age_to = "sink.y"', "connections[0].age_to", "Real input of sink"),
    ('age_to = "t.k_in"', "connections[0].age_to", "Real input of t: in_m, in_s"),
    ('age_to = "sink.u"', "connections[0].age_to", "no connection drives"),
    ('age_to = "sink"', "connections[0].age_to", "INSTANCE.INPUT"),
    ('preset = "nosuch.toml"', "connections[0].preset", "link preset file"),
]


@pytest.mark.parametrize("extra,key,fix", CASES, ids=[c[0].split("\n")[-1] for c in CASES])
def test_bad_link_key(fmus, tmp_path, extra, key, fix):
    p = problems(fmus, tmp_path, extra + "\n")
    assert len(p) == 1, p
    assert f": {key}:" in p[0] and fix in p[0].split("fix:", 1)[1] + p[0], p[0]
    assert p[0].startswith(f"{tmp_path / 'scenario.toml'}:")


TRACES = [("", "holds no delay"), ("0.001\nabc\n", ":2: 'abc' is not a number"),
          ("0.001\n-0.002\n", ":2: delay '-0.002' is negative")]


@pytest.mark.parametrize("body,problem", TRACES, ids=["empty", "non-numeric", "negative"])
def test_bad_trace_file(fmus, tmp_path, body, problem):
    (tmp_path / "d.csv").write_text(body)
    p = problems(fmus, tmp_path, 'delay_dist = "trace"\ndelay_trace = "d.csv"\n')
    assert len(p) == 1 and "connections[0].delay_trace" in p[0] and problem in p[0], p


def test_missing_trace_file(fmus, tmp_path):
    p = problems(fmus, tmp_path, 'delay_dist = "trace"\ndelay_trace = "gone.csv"\n')
    assert len(p) == 1 and "connections[0].delay_trace" in p[0] and "cannot read the trace file" in p[0]


def test_trace_relative_to_the_scenario_file(fmus, tmp_path):
    (tmp_path / "d.csv").write_text("0.001\n0.002\n\n0.003\n")
    s = load_scenario(write_scenario(tmp_path, text(fmus, 'delay_dist = "trace"\ndelay_trace = "d.csv"\n')))
    assert s.connections[0].link.trace == (0.001, 0.002, 0.003)


def test_override_is_named(fmus, tmp_path):
    p = problems(fmus, tmp_path, "", overrides={"connections[sink.u].loss": 3})
    assert len(p) == 1 and "--set connections[sink.u].loss" in p[0] and "connections[0].loss" in p[0]
    p = problems(fmus, tmp_path, "", overrides={"connections[src->sink].order": "lifo"})
    assert len(p) == 1 and "--set connections[src->sink].order" in p[0]


def test_unknown_link_key_lists_the_keys(fmus, tmp_path):
    p = problems(fmus, tmp_path, "los = 0.1\n")
    assert "unknown key 'los'" in p[0] and "loss" in p[0] and "spike_p" in p[0]


def test_preset_with_an_unknown_key(fmus, tmp_path):
    (tmp_path / "l.toml").write_text("loss = 0.1\nlossy = 1\n")
    p = problems(fmus, tmp_path, 'preset = "l.toml"\n')
    assert len(p) == 1 and "connections[0].preset" in p[0] and "unknown keys lossy" in p[0]


def test_preset_filled_in_and_own_keys_win(fmus, tmp_path):
    (tmp_path / "l.toml").write_text('loss = 0.1\norder = "fifo"\ndelay = 0.005\n')
    s = load_scenario(write_scenario(tmp_path, text(fmus, 'preset = "l.toml"\nloss = 0.2\n')))
    c = s.connections[0]
    assert (c.link.loss, c.link.order, float(c.delay)) == (0.2, "fifo", 0.002)
    # given by --set, the preset replaces the file's link keys; a --set key still wins
    s = load_scenario(write_scenario(tmp_path, text(fmus, "loss = 0.3\njitter = 0.001\n")),
                      {"connections[sink.u].preset": "l.toml"})
    c = s.connections[0]
    assert (c.link.loss, float(c.delay), float(c.jitter)) == (0.1, 0.005, 0.0)
    s = load_scenario(write_scenario(tmp_path, text(fmus, "loss = 0.3\n")),
                      {"connections[sink.u].preset": "l.toml", "connections[sink.u].loss": 0.25})
    assert s.connections[0].link.loss == 0.25


def test_cli_exit_2_and_no_run_folder(fmus, tmp_path, capsys):
    path = write_scenario(tmp_path, text(fmus, "loss = 7\n"))
    parser = argparse.ArgumentParser()
    add_run_subcommands(parser.add_subparsers(dest="cmd"))
    out = tmp_path / "run"
    args = parser.parse_args(["run", str(path), "--out", str(out), "--quiet"])
    assert args.func(args) == 2
    err = capsys.readouterr().err
    assert "connections[0].loss" in err and "nothing was run" in err
    assert not out.exists()


PRESETS = sorted((Path(__file__).resolve().parents[2] / "scenarios" / "links").glob("*.toml"))


def test_presets_load_from_set_and_cite_their_source(fmus, tmp_path):
    assert sorted(p.stem for p in PRESETS) == ["wifi", "wifi-powersave", "wired"]
    for p in PRESETS:
        assert "Source" in p.read_text() and "issue 25" in p.read_text()
        s = load_scenario(write_scenario(tmp_path, text(fmus, "")), {"connections[sink.u].preset": str(p)})
        assert s.connections[0].link is not None and s.connections[0].link.order == "latest"
    # the wifi figures: one-way 95th percentile 4 ms (half the 8 ms round trip), 0.12 % loss
    link = load_scenario(write_scenario(tmp_path, text(fmus, "")),
                         {"connections[sink.u].preset": str(PRESETS[[q.stem for q in PRESETS].index("wifi")])}
                         ).connections[0].link
    from statistics import NormalDist
    p95 = link.delay_median * math.exp(link.delay_sigma * NormalDist().inv_cdf(0.95))
    assert 0.0039 < p95 < 0.0041 and link.loss == 0.0012


def test_a_preset_link_travels_resolved_through_ssp(fmus, tmp_path):
    """write_ssp puts the preset's keys (and a trace's absolute path) in the archive: the link read
    back is the same model, wherever the archive goes."""
    from orchestrator.ssp import write_ssp

    (tmp_path / "l.toml").write_text('delay_dist = "trace"\ndelay_trace = "d.csv"\nloss = 0.1\ndelay = 0.004\n')
    (tmp_path / "d.csv").write_text("0.001\n0.002\n")
    src = write_scenario(tmp_path, text(fmus, 'preset = "l.toml"\n'))
    notes = write_ssp(src, tmp_path / "s.ssp")
    assert any("link model on connections[0]" in n and "loss = 0.1" in n for n in notes)
    a, b = load_scenario(src).connections[0], load_scenario(tmp_path / "s.ssp").connections[0]
    assert b.link.source.pop("delay_trace") == str(tmp_path / "d.csv") and a.link.source.pop("delay_trace") == "d.csv"
    assert (a.link.source, a.link.trace, a.delay) == (b.link.source, b.link.trace, b.delay)
