"""The shipped sweep studies (scenarios/sweeps/) as the last section of `quadfmu reproduce --sweeps`."""
from __future__ import annotations

from pathlib import Path

from .command import run_in_folder
from .spec import parse_sweep

SHIPPED = Path(__file__).resolve().parents[2] / "scenarios" / "sweeps"
REPORT_STUDIES = ("latency_study", "attitude_rate_study")


def report_section(out: Path, workers: int | None = None, flavour: str = "python") -> list[str]:
    """`quadfmu reproduce --sweeps`: runs the shipped studies into out/sweeps/NAME (resumable),
    copies their figures into out/figures and returns the report's section (markdown lines)."""
    import shutil

    md = ["## Sweeps on the flight test: motion-capture latency and attitude rate (`quadfmu sweep`)", "",
          "The study the paper could not do: each controller on the flight test against the fixed "
          "mocap -> controller delay and against the attitude sensor's rate (shipped sweep files in "
          "`scenarios/sweeps/`; every run in `sweeps/NAME/results.csv`).", ""]
    (out / "figures").mkdir(parents=True, exist_ok=True)
    for name in REPORT_STUDIES:
        d = out / "sweeps" / name
        sw = parse_sweep(SHIPPED / f"{name}.toml")
        _, files = run_in_folder(sw, d, workers=workers, build=False, flavour=flavour)
        lines = (d / "summary.md").read_text().splitlines()[1:]
        md += [f"### {name}", "", sw.description, "",
               *[("####" + ln[2:]) if ln.startswith("## ") else ln for ln in lines], ""]
        for f in files[1:]:
            dst = out / "figures" / f"sweep_{name}_{f.name}"
            shutil.copyfile(f, dst)
            md.append(f"![](figures/{dst.name})")
        md.append("")
    return md
