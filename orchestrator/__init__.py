"""Generic multirate FMI co-simulation orchestrator (knows nothing about quadrotors).

Public API::

    from orchestrator import run_scenario, load_scenario, load_run, ScenarioError
    result = run_scenario("scenarios/x.toml", overrides={"plant.mass": 1.4},
                          out_dir="runs/x", backend="fmi", progress=False)
    data = load_run(result.out_dir)      # {instance: {"time": array, var: array}}

See orchestrator/README.md for the scenario format and the semantics.
"""
# the public names, imported on first use: a command's start-up (its signal handlers first,
# ``signals.command_signals``) imports ``orchestrator.signals`` without numpy and fmpy
_PUBLIC = {"run_scenario": "scheduler", "load_scenario": "scenario", "load_run": "results",
           "load_run_info": "results", "RunResult": "scheduler", "Scenario": "model",
           "ScenarioError": "problems", "parse_set_args": "overrides", "summary_text": "scheduler",
           "RunOptions": "options"}
__all__ = list(_PUBLIC)


def __getattr__(name: str):
    mod = _PUBLIC.get(name)
    if mod is None:
        raise AttributeError(f"module 'orchestrator' has no attribute {name!r}")
    import importlib

    return getattr(importlib.import_module(f".{mod}", __name__), name)
