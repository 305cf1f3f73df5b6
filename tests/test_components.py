"""Every component against its contract (issue 16), found by quadfmu.components, not listed.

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
from plant.parameters import Var
from quadfmu.model_description import BASE_UNITS

CONTROLLERS = controller_classes()
ADAPTERS = adapters()
DT = 0.005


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
        assert isinstance(r, Var), f"{cls.__name__}.{r[0]}: a table row is a plant.parameters.Var"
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


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_controller_gains_file_holds_exactly_the_declared_gains(name):
    from controllers.common import GAINS_DIR

    path = GAINS_DIR / f"{name}.toml"
    assert path.is_file(), f"controller {name!r} has no gains file {path}"
    data = tomllib.loads(path.read_text())
    in_file = set(data.get("gains", data))
    declared = {g.name for g in CONTROLLERS[name].GAINS}
    assert in_file == declared, (f"{path.name}: missing {sorted(declared - in_file)}, "
                                 f"not declared by {CONTROLLERS[name].__name__}.GAINS {sorted(in_file - declared)}")


def test_every_controller_has_an_fmu_script():
    assert CONTROLLERS, "no controller discovered"
    missing = sorted(set(CONTROLLERS) - set(controller_fmus()))
    assert not missing, f"no fmus/*_fmu.py adapts the controllers {missing} (see controllers/README.md)"


@pytest.mark.parametrize("script", sorted(ADAPTERS))
def test_fmu_adapter_contract(script):
    check_adapter(ADAPTERS[script])


def test_discovery_finds_the_shipped_components():
    """Guards the discovery itself: the four autopilots and the eight FMU scripts are found."""
    assert {"smc", "mrac", "asmc", "pid"} <= set(CONTROLLERS)
    assert {"QuadrotorPlant", "Sensor", "Faults", "Trajectory", "SMC", "MRAC", "ASMC", "PID"} <= {
        c.__name__ for c in ADAPTERS.values()}
