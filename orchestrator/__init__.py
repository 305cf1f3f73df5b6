"""Generic multirate FMI co-simulation orchestrator (knows nothing about quadrotors).

Public API::

    from orchestrator import run_scenario, load_scenario, load_run, ScenarioError
    result = run_scenario("scenarios/x.toml", overrides={"plant.mass": 1.4},
                          out_dir="runs/x", backend="fmi", progress=False)
    data = load_run(result.out_dir)      # {instance: {"time": array, var: array}}

See orchestrator/README.md for the scenario format and the semantics.
"""
from .results import load_run, load_run_info
from .model import Scenario
from .options import RunOptions
from .overrides import parse_set_args
from .problems import ScenarioError
from .scenario import load_scenario
from .scheduler import RunResult, run_scenario, summary_text

__all__ = ["run_scenario", "load_scenario", "load_run", "load_run_info", "RunOptions", "RunResult", "Scenario",
           "ScenarioError", "parse_set_args", "summary_text"]
