"""Every component against its contract, found by quadfmu.components, not listed.

* a controller (a ``controllers.common.Controller`` subclass in controllers/): its gains file
  ``controllers/gains/<NAME>.toml`` holds exactly the gains it declares, and an FMU script in
  fmus/ adapts it;
* an FMU adapter (every ``fmus/*_fmu.py``): its variable tables have the one shape
  (name, unit, description, start), unique names, units the build knows, and at hover (inputs
  from a hovering plant, its sensors and a hover reference) one step gives finite outputs.
"""
from __future__ import annotations

import math
import tomllib

import pytest

from quadfmu.components import adapters, controller_classes, controller_fmus
from modelkit.schema import Var
from quadfmu.model_description import BASE_UNITS

CONTROLLERS = controller_classes()
ADAPTERS = adapters()
DT = 0.005
# the templates a newcomer copies (controllers/README.md, fmus/README.md): each ships FMU_SCRIPT
TEMPLATES = ("controllers.controller_template", "plant.sensor_template", "controllers.trajectory_template")


def hover_inputs() -> dict[str, float]:
    """Every input an adapter may have, at hover 1 m above the origin: the plant's outputs after
    one step at the hover thrust, the same as measurements (``*_m``), a hover reference, the
    hover thrusts and healthy rotors.  An adapter input missing here fails the test below."""
    from controllers.common import REFERENCE_NAMES
    from plant.quadrotor import OUTPUT_NAMES, Quadrotor

    q = Quadrotor({"z0": -1.0})
    hover = q.params["mass"] * q.params["g"] / 4.0
    q.set_inputs(hover, hover, hover, hover)
    q.step(0.0, DT)
    state = dict(zip(OUTPUT_NAMES, q.outputs()))
    ref = dict.fromkeys(REFERENCE_NAMES, 0.0) | {"z_ref": -1.0}
    return (state | {f"{n}_m": v for n, v in state.items()} | ref
            | {f"T{i}": hover for i in range(1, 5)} | {f"eta{i}": 1.0 for i in range(1, 5)})


def check_adapter(cls) -> None:
    """The adapter contract (used for the shipped adapters and for the templates' scripts)."""
    rows = [*cls.PARAMETERS, *cls.INPUTS, *cls.OUTPUTS]
    names = [r.name for r in rows]
    assert len(names) == len(set(names)), f"{cls.__name__}: a variable name is declared twice"
    for r in rows:
        assert isinstance(r, Var), f"{cls.__name__}.{r[0]}: a table row is a modelkit.schema.Var"
        name, unit, desc, start = r.name, r.unit, r.description, r.start
        assert name.isidentifier() and isinstance(desc, str) and desc, f"{cls.__name__}.{name}"
        assert unit == "1" or unit in BASE_UNITS, (
            f"{cls.__name__}.{name}: unit {unit!r} unknown to the build: add it to "
            "quadfmu.model_description.BASE_UNITS (or use '1' for dimensionless)")
        assert isinstance(start, (int, float)) and math.isfinite(start), f"{cls.__name__}.{name}: start {start!r}"
    inst = cls(instance_name="conformance")
    assert inst.exit_initialization_mode(), f"{cls.__name__}: initialisation with the default parameters failed"
    hover = hover_inputs()
    missing = [r.name for r in cls.INPUTS if r.name not in hover]
    assert not missing, f"{cls.__name__}: no hover value for inputs {missing}: add them to hover_inputs()"
    for r in cls.INPUTS:
        setattr(inst, r.name, hover[r.name])
    assert inst.do_step(1.0, DT), f"{cls.__name__}: doStep at hover failed"
    bad = {r.name: getattr(inst, r.name) for r in cls.OUTPUTS if not math.isfinite(getattr(inst, r.name))}
    assert not bad, f"{cls.__name__}: non-finite outputs at hover {bad}"


def _template_controller():
    from controllers.controller_template import TemplateController

    return TemplateController


@pytest.mark.parametrize("name", [*sorted(CONTROLLERS), "template"])
def test_controller_gains_file_holds_exactly_the_declared_gains(name):
    from controllers.common import GAINS_DIR

    cls = CONTROLLERS[name] if name in CONTROLLERS else _template_controller()
    path = GAINS_DIR / f"{name}.toml"
    assert path.is_file(), f"controller {name!r} has no gains file {path}"
    data = tomllib.loads(path.read_text())
    in_file = set(data.get("gains", data))
    declared = {g.name for g in cls.GAINS}
    assert in_file == declared, (f"{path.name}: missing {sorted(declared - in_file)}, "
                                 f"not declared by {cls.__name__}.GAINS {sorted(in_file - declared)}")


def test_every_controller_has_an_fmu_script():
    assert CONTROLLERS, "no controller discovered"
    missing = sorted(set(CONTROLLERS) - set(controller_fmus()))
    assert not missing, f"no fmus/*_fmu.py adapts the controllers {missing} (see controllers/README.md)"


@pytest.mark.parametrize("script", sorted(ADAPTERS))
def test_fmu_adapter_contract(script):
    check_adapter(ADAPTERS[script])


@pytest.mark.parametrize("script", sorted(ADAPTERS))
def test_every_fmu_has_a_c_twin(script):
    """Twins, not forks: every component has native FMUs, so every adapter's model has its C twin
    beside it (quadfmu.native.twin_source: the controller's module, else MODEL_MODULE), and
    --flavour native runs every shipped scenario (tests/quadfmu/test_native_scenarios.py would only skip
    a scenario with a component that has none)."""
    from quadfmu.native import twin_source

    cls = ADAPTERS[script]
    if twin_source(cls) is None:
        ctrl = getattr(cls, "CONTROLLER", None)
        module = ctrl.__module__ if ctrl is not None else getattr(cls, "MODEL_MODULE", None)
        where = (f"{module.replace('.', '/')}.c" if module else
                 "<package>/<module>.c beside the model, and MODEL_MODULE = \"<package>.<module>\" in the adapter")
        pytest.fail(f"fmus/{script}.py ({cls.__name__}) has no C twin: write {where} "
                    "(fmus/c/README.md 'How to add a model'; the twin test is tests/fmus/test_native.py)")


def test_discovery_finds_the_shipped_components():
    """Guards the discovery itself: the four autopilots and the eight FMU scripts are found."""
    assert {"smc", "mrac", "asmc", "pid"} <= set(CONTROLLERS)
    assert {"QuadrotorPlant", "Sensor", "Faults", "Trajectory", "SMC", "MRAC", "ASMC", "PID"} <= {
        c.__name__ for c in ADAPTERS.values()}



def _template_adapter(module: str):
    """The adapter class that a template's FMU_SCRIPT defines, run as a script in fmus/ runs."""
    import importlib
    import sys

    from quadfmu.build import FMU_SOURCES

    if str(FMU_SOURCES) not in sys.path:
        sys.path.insert(0, str(FMU_SOURCES))
    from quadfmu_slave import ModelSlave

    ns = {"__name__": f"{module.rsplit('.', 1)[1]}_fmu"}
    exec(compile(importlib.import_module(module).FMU_SCRIPT, f"{module}.FMU_SCRIPT", "exec"), ns)
    (cls,) = [c for c in ns.values() if isinstance(c, type) and issubclass(c, ModelSlave)
              and c.__module__ == ns["__name__"]]
    return cls


@pytest.mark.parametrize("module", TEMPLATES)
def test_template_fmu_script_meets_the_adapter_contract(module):
    check_adapter(_template_adapter(module))


def test_controller_template_holds_a_hover_with_true_and_biased_beliefs():
    """From 0.5 m off and 10 degrees of roll: within 1 mm (true beliefs) and 5 cm (mass -25 %,
    inertia +30 %: the altitude integrator removes the offset) over the last 5 s of 20 s."""
    from quadfmu.closed_loop import hover_reference, rms_position_error, run_closed_loop

    start = {"x0": 0.5, "z0": -1.0, "phi0": 0.17}
    biased = {"mass_hat": 0.9, "Ixx_hat": 0.016, "Iyy_hat": 0.016, "Izz_hat": 0.029}
    for beliefs, bound in (({}, 0.001), (biased, 0.05)):
        res = run_closed_loop(_template_controller()(beliefs), hover_reference(), 20.0, plant_params=start)
        assert res["t"][-1] > 19.9 and rms_position_error(res, 15.0) < bound, beliefs


def test_trajectory_template_derivatives_are_analytic():
    """Velocity .. snap of the template are the derivatives of its position (central differences)."""
    import numpy as np

    from controllers.trajectory_template import TemplateTrajectory

    tr = TemplateTrajectory({"amplitude": 2.0, "period": 7.0})
    h = 1e-5
    for t in np.linspace(0.01, 20.0, 97):
        r = np.array(tr.at(t))
        d = (np.array(tr.at(t + h)) - np.array(tr.at(t - h))) / (2 * h)
        for lo, hi in (((0, 1, 2), (4, 5, 6)), ((4, 5, 6), (8, 9, 10)), ((8, 9, 10), (12, 13, 14)),
                       ((12, 13, 14), (15, 16, 17))):
            assert np.allclose(d[list(lo)], r[list(hi)], atol=1e-5 * (1 + np.abs(r[list(hi)]).max()), rtol=0)


def test_sensor_template_is_reproducible_and_checks_its_parameters():
    import numpy as np

    from plant.sensor_template import TemplateAltimeter

    a, b = TemplateAltimeter({"seed": 3}), TemplateAltimeter({"seed": 3})
    xs = [a.sample(0.01 * k, -1.0) for k in range(2000)]
    assert xs == [b.sample(0.01 * k, -1.0) for k in range(2000)]
    assert abs(np.mean(xs) - 1.0) < 0.01 and abs(np.std(xs) - 0.05) < 0.005
    with pytest.raises(ValueError, match="noise_altitude"):
        TemplateAltimeter({"noise_altitude": -1.0})


def test_a_controller_fmu_script_without_its_tables_is_refused_naming_the_fix():
    """The gains reach a controller FMU through controller_tables (Controller.parameter_table:
    the beliefs, then the gains file's values); a script that forgets it fails at once."""
    import sys

    from quadfmu.build import FMU_SOURCES

    if str(FMU_SOURCES) not in sys.path:
        sys.path.insert(0, str(FMU_SOURCES))
    from quadfmu_slave import ControllerSlave, controller_tables

    from controllers.common import load_gains
    from controllers.smc import SlidingModeController

    params, _, _ = controller_tables(SlidingModeController)
    starts = {v.name: v.start for v in params}
    assert all(starts[k] == v for k, v in load_gains("smc").items() if k in starts and not isinstance(v, str))
    with pytest.raises(TypeError, match=r"Forgot: no PARAMETERS; write PARAMETERS, INPUTS, OUTPUTS = "
                                        r"controller_tables\(SlidingModeController\)"):
        type("Forgot", (ControllerSlave,), {"CONTROLLER": SlidingModeController})
