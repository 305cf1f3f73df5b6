"""The interface reference of every FMU, generated from the variable tables.

One generator, two renderings of the same rows: ``docs/fmus/<Name>.md`` (committed) and
``documentation/index.html`` inside every FMU of both flavours (FMI's place for it; the build
adds it, :func:`html`).  The rows come from :func:`quadfmu.model_description.describe`, the very
description the modelDescription.xml is written from, so the reference cannot say another name,
unit, start or range than the FMU: ``tests/fmus/test_fmu_reference.py`` regenerates the pages and
compares them with the committed ones and with every built FMU's modelDescription.xml.

Per variable: name, causality, variability, type (FMI 2.0 / FMI 3.0), unit (and display unit),
start (``calculated``: the FMU computes it during initialisation and declares no start), range
(min / max), description and the paper's equations: every ``(N)`` or ``(SN)`` of the
description that is not an item code (``clip (0): ...``, followed by a colon).

``docs/fmus/wiring.md``: the wiring of the shipped closed loop, generated from
:data:`WIRING_SCENARIO` (the demo's scenario): which outputs feed which inputs, at which rates,
through which link (direct copy, or delayed and with jitter).

The committed pages are written by :mod:`quadfmu.docpages` (``python -m quadfmu.docpages``);
this module only renders (it imports neither the build nor the native flavour, which call it).
"""
from __future__ import annotations

import html as _html
import re
from pathlib import Path

from quadfmu import model_description as md

REPO = Path(__file__).resolve().parent.parent
DOCS = REPO / "docs" / "fmus"
WIRING_SCENARIO = REPO / "scenarios" / "spiral_asmc_faults.toml"
INDEX_HTML = "documentation/index.html"
REGENERATE = "python -m quadfmu.docpages"
EQUATION = re.compile(r"\((S?\d{1,2})\)(?!:)")
COLUMNS = ("name", "causality", "variability", "type", "unit", "start", "range", "description", "equation")
SECTIONS = (("parameter", "Parameters"), ("input", "Inputs"), ("output", "Outputs"))


def equations(description: str) -> str:
    """The paper's equations a description cites, in order, each once: ``(7), (S2)``."""
    seen: list[str] = []
    for e in EQUATION.findall(description):
        if e not in seen:
            seen.append(e)
    return ", ".join(f"({e})" for e in seen)


def _value(v: md.Variable, x) -> str:
    if v.declared_type is not None:
        return f"{v.declared_type(int(x)).name} ({int(x)})"
    if isinstance(x, bool):
        return "true" if x else "false"
    return repr(float(x)) if v.type == "Real" else str(int(x))


def _range(v: md.Variable) -> str:
    if v.min is None and v.max is None:
        return ""
    if v.max is None:
        return f">= {_value(v, v.min)}"
    if v.min is None:
        return f"<= {_value(v, v.max)}"
    return f"[{_value(v, v.min)}, {_value(v, v.max)}]"


def row(v: md.Variable) -> dict[str, str]:
    """One variable as the reference shows it (the columns of :data:`COLUMNS`)."""
    kind = f"{v.type} / {md.FMI3_TYPES[v.type]}"
    if v.declared_type is not None:
        kind = f"Enumeration {v.declared_type.__name__}"
    unit = v.unit or "1"
    if v.display_unit:
        unit += f" (shown in {v.display_unit})"
    return {"name": v.name, "causality": v.causality, "variability": v.variability, "type": kind,
            "unit": unit, "start": _value(v, v.start) if v.has_start else "calculated",
            "range": _range(v), "description": v.description, "equation": equations(v.description)}


def _flavours(cls, twin: bool) -> list[str]:
    from pythonfmu import Fmi2Slave

    from quadfmu import linkfmu

    if not issubclass(cls, Fmi2Slave):   # a native-only FMU (the link FMU, in its own folder)
        base = f"build/fmus/{linkfmu.LINKS_DIR}"
        return [f"`{base}/native/{cls.__name__}.fmu`: native C, FMI 2.0 (source FMU)",
                f"`{base}/native/fmi3/{cls.__name__}.fmu`: native C, FMI 3.0 (source FMU)"]
    out = [f"`build/fmus/{cls.__name__}.fmu`: pythonfmu, FMI 2.0 (needs the building Python)"]
    if twin:
        out += [f"`build/fmus/native/{cls.__name__}.fmu`: native C twin, FMI 2.0 (source FMU)",
                f"`build/fmus/native/fmi3/{cls.__name__}.fmu`: native C twin, FMI 3.0 (source FMU)"]
    return out


def _facts(info: md.ModelInfo) -> list[tuple[str, str]]:
    exp = info.default_experiment
    return [
        ("Outputs", "sampled at communication points, held over the step (variability discrete)"
         if info.sampled else "the state after the step (continuous; integrated over the step)"),
        ("Step semantics", f"{info.step_semantics} (orchestrator/stepsemantics.py)"),
        ("Direct feedthrough", "every output depends on every input at the same instant"
         if info.feedthrough else "none (no output depends on an input at the same instant)"),
        ("Default experiment", f"{exp['startTime']} s to {exp['stopTime']} s, step {exp['stepSize']} s"),
        ("Reference result", f"extra/org.fmi-standard.fmi-ls-ref/{info.model_identifier}_out.csv inside the FMU "
         "(FMI-LS-REF): the outputs over the default experiment with the default parameters and the "
         "inputs at their start values"),
    ]


def _page(cls, twin: bool) -> tuple[md.ModelInfo, list]:
    """(description, blocks): a block is ("p", text), ("list", items), ("facts", pairs),
    ("h2", title) or ("table", header, rows)."""
    info = md.describe(cls)
    blocks: list = [("p", info.description), ("list", _flavours(cls, twin)), ("facts", _facts(info))]
    for causality, title in SECTIONS:
        vs = info.of(causality)
        if vs:
            blocks += [("h2", f"{title} ({len(vs)})"),
                       ("table", COLUMNS, [[row(v)[c] for c in COLUMNS] for v in vs])]
    for enum in info.enumerations():
        blocks += [("h2", f"Enumeration {enum.__name__}"), ("p", " ".join((enum.__doc__ or "").split())),
                   ("table", ("item", "value"), [[m.name, str(int(m))] for m in enum])]
    return info, blocks


HEADER = ("Generated by `{cmd}` from the variable tables (the source of the modelDescription.xml); "
          "do not edit.  Units are SI; a display unit is what a tool may show.  start "
          "`calculated`: the FMU computes the value during initialisation (no start declared).")


def markdown(cls, twin: bool) -> str:
    """docs/fmus/<Name>.md of an adapter class (``twin``: it has a native C twin)."""
    info, blocks = _page(cls, twin)
    out = [f"# {info.model_identifier}", "", HEADER.format(cmd=REGENERATE), ""]
    for b in blocks:
        if b[0] == "p":
            out += [b[1], ""]
        elif b[0] == "list":
            out += [f"- {x}" for x in b[1]] + [""]
        elif b[0] == "facts":
            out += [f"- **{k}**: {v}" for k, v in b[1]] + [""]
        elif b[0] == "h2":
            out += [f"## {b[1]}", ""]
        else:
            out += ["| " + " | ".join(b[1]) + " |", "|" + "---|" * len(b[1])]
            out += ["| " + " | ".join(c.replace("|", "\\|") for c in r) + " |" for r in b[2]] + [""]
    return "\n".join(out)


def html(cls, twin: bool) -> str:
    """documentation/index.html of an adapter class's FMUs (the same rows as :func:`markdown`)."""
    info, blocks = _page(cls, twin)
    e = _html.escape
    name = e(info.model_identifier)
    out = ["<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
           f"<title>{name}</title>",
           "<style>body{font-family:sans-serif;max-width:80em;margin:1em auto}table{border-collapse:"
           "collapse}td,th{border:1px solid #bbb;padding:2px 6px;vertical-align:top;text-align:left}"
           "</style>", "</head>", "<body>", f"<h1>{name}</h1>",
           f"<p><em>{e(HEADER.format(cmd=REGENERATE).replace('`', ''))}</em></p>"]
    for b in blocks:
        if b[0] == "p":
            out.append(f"<p>{e(b[1])}</p>")
        elif b[0] == "list":
            out += ["<ul>"] + [f"<li>{e(x.replace('`', ''))}</li>" for x in b[1]] + ["</ul>"]
        elif b[0] == "facts":
            out += ["<ul>"] + [f"<li><strong>{e(k)}</strong>: {e(v)}</li>" for k, v in b[1]] + ["</ul>"]
        elif b[0] == "h2":
            out.append(f"<h2>{e(b[1])}</h2>")
        else:
            out += ["<table>", "<tr>" + "".join(f"<th>{e(c)}</th>" for c in b[1]) + "</tr>"]
            out += ["<tr>" + "".join(f"<td>{e(c)}</td>" for c in r) + "</tr>" for r in b[2]] + ["</table>"]
    out += ["</body>", "</html>", ""]
    return "\n".join(out)


def _rate(inst) -> str:
    if inst.continuous:
        return "continuous" + (f" (steps <= {float(inst.period)} s)" if inst.period else "")
    hz = 1 / inst.period
    return f"{float(hz):g} Hz" if hz.denominator == 1 else f"every {float(inst.period)} s"


def _link(c) -> str:
    link = getattr(c, "link", None)   # a link model (loss, random delays, ...): its keys as given
    if not c.delay and not c.jitter and link is None:
        return "direct"
    parts = [f"delay {float(c.delay)} s"] if c.delay else []
    if c.jitter:
        parts.append(f"jitter up to {float(c.jitter)} s")
    if link is not None:
        parts.append("link model " + ", ".join(f"{k} = {v}" for k, v in sorted(link.source.items())))
    return ", ".join(parts)


def wiring(scenario: Path = WIRING_SCENARIO) -> str:
    """docs/fmus/wiring.md: the connections of ``scenario``, one row per producer, consumer and
    link, with the variables (output -> input) it carries."""
    from orchestrator import load_scenario

    scen = load_scenario(scenario)
    groups: dict[tuple, list[str]] = {}
    for c in scen.connections:
        key = (c.src, c.dst, _link(c))
        groups.setdefault(key, []).append(c.src_var if c.src_var == c.dst_var else f"{c.src_var} -> {c.dst_var}")
    rel = scenario.relative_to(REPO) if scenario.is_relative_to(REPO) else scenario
    out = [f"# Wiring of the shipped closed loop ({scen.name})", "",
           f"Generated by `{REGENERATE}` from `{rel}` (the loop `quadfmu demo` runs); do not edit.  "
           f"{scen.description}.  Algorithm: {scen.algorithm}; {float(scen.start)} s to {float(scen.stop)} s.", "",
           "## Instances", "", "| instance | FMU | rate | step semantics |", "|---|---|---|---|"]
    for name, inst in scen.instances.items():
        fmu = Path(inst.fmu.path).stem
        out.append(f"| {name} | [{fmu}]({fmu}.md) | {_rate(inst)} | {inst.step_semantics} |")
    out += ["", "## Connections", "",
            "Each output is read by its consumer at the consumer's own communication points (a "
            "sampled producer's value is held between its steps); `direct`: the producer's current "
            "value, copied.", "",
            "| from | to | at the rates | link | variables (output -> input; one name: the same on both) |",
            "|---|---|---|---|---|"]
    for (src, dst, link), names in groups.items():
        rates = f"{_rate(scen.instances[src])} -> {_rate(scen.instances[dst])}"
        out.append(f"| {src} | {dst} | {rates} | {link} | {', '.join(names)} |")
    out.append("")
    return "\n".join(out)
