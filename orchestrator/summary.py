"""The result of a run (:class:`RunResult`) and its end-of-run paragraph (:func:`summary_text`)."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from .results import load_run


@dataclass
class RunResult:
    status: str                 # completed | stopped | <condition status, e.g. crashed> | failed | interrupted
    exit_code: int              # 0 completed / non-failure stop, 1 failed / crashed / interrupted
    t_end: float                # simulated time reached (s)
    message: str
    out_dir: Path
    wall_time: float
    info: dict = field(repr=False, default_factory=dict)   # the content of run.json
    data: dict | None = field(repr=False, default=None)    # recording "memory" / "both": what load() returns

    @property
    def ok(self) -> bool:
        return self.exit_code == 0

    def load(self):
        """{instance: {"time": array, var: array}} (see results.load_run): the values kept in
        memory (``run_scenario(..., recording="memory" or "both")``), else read from the CSVs."""
        return self.data if self.data is not None else load_run(self.out_dir)


def engine_name(backend: str | None) -> str | None:
    """The command line's name of a registered backend (``--engine``): ``inprocess`` for the
    python backend (the models' Python classes in this process), the others as registered."""
    return "inprocess" if backend == "python" else backend


def summary_text(result: RunResult, extra: str | None = None) -> str:
    """One paragraph: status, simulated and wall time, real-time factor, where the results are."""
    info = result.info or {}
    st = info.get("status", {})
    sim = info.get("simulated_s") or 0.0
    rtf = info.get("real_time_factor")
    parts = [f"Run {info.get('name', '')!r} ({engine_name(info.get('backend'))}, {info.get('algorithm')}, seed "
             f"{info.get('seed')}): {result.status.upper()}: {result.message}."]
    parts.append(f"Simulated {sim:.3f} s in {result.wall_time:.2f} s wall"
                 + (f" ({rtf:.1f}x real time)." if rtf else "."))
    if st.get("log"):
        parts.append("Last log lines of " + str(st.get("instance")) + ": " + " | ".join(st["log"][-5:]) + ".")
    if extra:
        parts.append(extra.strip())
    parts.append(f"Results in {result.out_dir}.")
    return " ".join(parts)
