"""Shared base of the project's pythonfmu adapters (bundled into every FMU).

An adapter declares its variables as tables of ``modelkit.schema.Var`` rows
``(name, unit, description, start)`` and implements two hooks:

* ``setup(self)``: called once at exitInitializationMode; builds the model
  from the parameter attributes and sets the initial outputs.
* ``step(self, t, dt)``: reads the input attributes, calls the model and
  writes the output attributes.

Either hook may raise ``ValueError`` (or any exception) for bad input: the base
never lets an exception reach the host (pythonfmu turns those into fmi2Fatal,
after which a host that calls again can crash).  It logs the message with
fmi2Error status, marks the instance failed and returns a non-OK status from
this and every later doStep, so a host that keeps calling gets errors, not a
crash.  Physics and control logic live in plant/ and controllers/, never here.

FMU state (canGetAndSetFMUstate): pythonfmu's default saves the registered
variables only; ``_get_fmu_state`` here deep-copies the whole instance state
(every attribute of the adapter: variables, ``self.model`` with its numpy
Generators, the failed flag, ...) except pythonfmu's own bookkeeping, and
``_set_fmu_state`` restores a deep copy, so a state can be restored many times.
The state is a Python object (not serialisable: canSerializeFMUstate stays false).

Inside an FMU this module, like everything in the FMU's resources, is imported
under a prefix of its extraction folder (fmus/native/quadfmu_boot.py), so FMUs
never share it.
"""
from __future__ import annotations

import copy
import os
import uuid
from operator import attrgetter

from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status

from modelkit.schema import calculated, fmi_type, table

_GUID_NAMESPACE = uuid.UUID("6f1d5c1e-8a36-4a5e-9a55-2f4b1f0f4a11")


def _variability(start, sampled: bool):
    """Inputs and outputs: discrete when sampled at communication points (SAMPLED), as
    quadfmu.model_description describes them (Integer/Boolean: always discrete, below)."""
    return Fmi2Variability.discrete if sampled else Fmi2Variability.continuous


# pythonfmu's per-instance bookkeeping and the get/set caches: never part of an FMU state
_NOT_STATE = frozenset(("vars", "log_queue", "instance_name", "resources", "visible", "guid",
                        "_real_names", "_get_cache", "_set_cache"))


class ModelSlave(Fmi2Slave):
    """Base class: variable tables -> registered Real / Integer (and Enumeration) / Boolean
    variables, safe hooks."""

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        for attr in ("PARAMETERS", "INPUTS", "OUTPUTS"):   # one table shape: modelkit.schema.Var rows
            setattr(cls, attr, table(*getattr(cls, attr)))

    author = "quadfmu developers"   # version: quadfmu/build.py writes the modelDescription (the package's)
    license = "MIT"

    # how quadfmu.model_description describes the FMU (its module docstring):
    SAMPLED = False       # outputs sampled at communication points (variability discrete)
    FEEDTHROUGH = False   # outputs depend on the inputs at the same instant
    PARAMETERS: tuple = ()   # modelkit.schema.Var rows (name, unit, description, start)
    INPUTS: tuple = ()       # (plain tuples are turned into Var rows when the class is made)
    OUTPUTS: tuple = ()

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        # GUID: derived from the sources at build time (changes when the model changes)
        src_hash = os.environ.get("QUADFMU_SOURCE_HASH")
        if src_hash:
            self.guid = uuid.uuid5(_GUID_NAMESPACE, f"{type(self).__name__}:{src_hash}")
        self.failed = False
        self.units: dict[str, str] = {}
        self._real_names: dict[int, str] = {}   # value reference -> attribute (every declared Real)
        self._get_cache: dict = {}              # tuple of vrs -> attrgetter
        self._set_cache: dict = {}              # tuple of vrs -> tuple of attribute names
        sampled = self.SAMPLED
        for v in self.PARAMETERS:
            self._declare(v, Fmi2Causality.parameter, Fmi2Variability.fixed, None)
        for v in self.INPUTS:
            self._declare(v, Fmi2Causality.input, _variability(v.start, sampled), None)
        for v in self.OUTPUTS:
            self._declare(v, Fmi2Causality.output, _variability(v.start, sampled),
                          Fmi2Initial.calculated if v.initial == "calculated" else Fmi2Initial.exact)

    def _declare(self, v, causality, variability, initial):
        # the start's Python type: float Real, int Integer, bool Boolean, a Codes member Enumeration
        # (registered with pythonfmu as an Integer: FMI 2.0 reads and writes Enumerations with
        # fmi2Get/SetInteger; the modelDescription, written by quadfmu.model_description, says
        # Enumeration with its TypeDefinition)
        kind = fmi_type(v.start)
        if kind == "Enumeration":
            kind = "Integer"
        setattr(self, v.name, {"Real": float, "Integer": int, "Boolean": bool}[kind](v.start))
        self.units[v.name] = v.unit
        if kind != "Real" and variability == Fmi2Variability.continuous:
            variability = Fmi2Variability.discrete   # FMI: Integer and Boolean are never continuous
        kw = dict(causality=causality, variability=variability, description=v.description)
        if initial is not None:
            kw["initial"] = initial
        var = {"Real": Real, "Integer": Integer, "Boolean": Boolean}[kind](v.name, **kw)
        self.register_variable(var)
        if kind == "Real":
            self._real_names[var.value_reference] = v.name

    # -- fast get_real / set_real ---------------------------------------------------
    # pythonfmu's versions look every variable up, check its type and call a lambda
    # getter/setter per variable (about 0.8 us each; 13 us for the plant's 17 outputs).
    # Every variable declared here is a Real plain attribute, so a request for a tuple of
    # value references becomes one attrgetter call (get) or one dict update (set), built
    # at the first request and cached by the tuple.  Same values, same float() conversion;
    # a request naming anything else (unknown vr, a variable registered another way, a
    # name the class defines as a property) takes pythonfmu's path, errors included.
    def get_real(self, vrs):
        key = tuple(vrs)
        g = self._get_cache.get(key)
        if g is None:
            g = self._get_cache[key] = self._fast_getter(key)
        if g is False:
            return super().get_real(vrs)
        if len(key) == 1:
            return [float(g(self))]
        return list(map(float, g(self)))

    def set_real(self, vrs, values):
        key = tuple(vrs)
        names = self._set_cache.get(key)
        if names is None:
            names = self._set_cache[key] = self._fast_setter(key)
        if names is False or len(values) != len(names):
            if self._settable(vrs, "fmi2SetReal"):
                super().set_real(vrs, values)
            return None
        self.__dict__.update(zip(names, values))

    def set_integer(self, vrs, values):
        if self._settable(vrs, "fmi2SetInteger"):
            super().set_integer(vrs, values)

    def set_boolean(self, vrs, values):
        if self._settable(vrs, "fmi2SetBoolean"):
            super().set_boolean(vrs, values)

    def set_string(self, vrs, values):
        if self._settable(vrs, "fmi2SetString"):
            super().set_string(vrs, values)

    # -- the calling rules pythonfmu does not check: an output is never set, a parameter (fixed)
    # only before exit_initialization_mode, nothing after terminate, no do_step after terminate:
    # an error logged, nothing set (the FMU binary, native/quadfmu_pyboot.c, makes a call that
    # logged an error fmi2Error; an exception would be pythonfmu's fmi2Fatal)
    _mode = "instantiated"

    def _settable(self, vrs, fn: str) -> bool:
        for vr in vrs:
            var = self.vars.get(vr)
            if var is None:
                continue   # pythonfmu's own error follows
            why = None
            if self._mode == "terminated":
                why = f"not allowed after fmi2Terminate ({var.name})"
            elif var.causality == Fmi2Causality.output:
                why = f"{var.name} is an output and cannot be set"
            elif (var.causality == Fmi2Causality.parameter and var.variability == Fmi2Variability.fixed
                  and self._mode == "step"):
                why = f"parameter {var.name} (variability fixed) can be set only before ExitInitializationMode"
            if why:
                self.log(f"{self.instance_name}: {fn}: {why}", Fmi2Status.error)
                return False
        return True

    def enter_initialization_mode(self):
        self._mode = "initialization"

    def terminate(self):
        self._mode = "terminated"

    def _plain_names(self, key):
        names = []
        for vr in key:
            name = self._real_names.get(vr) if isinstance(vr, int) else None
            if name is None or hasattr(type(self), name) or self.vars.get(vr) is None:
                return None
            names.append(name)
        return tuple(names)

    def _fast_getter(self, key):
        names = self._plain_names(key)
        return attrgetter(*names) if names else False

    def _fast_setter(self, key):
        names = self._plain_names(key)
        if names is None:
            return False
        for vr in key:   # inputs only: outputs, parameters and constants take set_real's checks
            if self.vars[vr].setter is None or self.vars[vr].causality != Fmi2Causality.input:
                return False
        return names

    def _quadfmu_plan(self, setting, vrs):
        """For the FMU binary's fast fmi2SetReal (setting) / fmi2GetReal (native/quadfmu_pyboot.c):
        the names of the attributes those value references are, which the wrapper then writes into
        / reads from this instance's ``__dict__`` itself (what set_real / get_real do on their fast
        path); None: the wrapper calls pythonfmu (set_real / get_real) for this array.  Asked once
        per distinct array."""
        cls, base = type(self), ModelSlave
        if (cls.set_real is not base.set_real) if setting else (cls.get_real is not base.get_real):
            return None
        key = tuple(vrs)
        if setting:
            return self._fast_setter(key) or None
        return self._plain_names(key) or None

    # -- hooks for subclasses ---------------------------------------------------
    def setup(self) -> None:  # pragma: no cover - overridden
        pass

    def step(self, t: float, dt: float) -> None:  # pragma: no cover - overridden
        raise NotImplementedError

    def parameter_values(self) -> dict[str, float]:
        """Current parameter values by name."""
        return {v.name: getattr(self, v.name) for v in self.PARAMETERS}

    # -- FMI entry points (never raise) ---------------------------------------------
    def _fail(self, where: str, err: BaseException, t: float | None = None) -> None:
        self.failed = True
        at = f" at t = {t!r} s" if t is not None else ""
        self.log(f"{self.instance_name}: {where}{at}: {err}", Fmi2Status.error)

    def exit_initialization_mode(self):
        self._mode = "step"
        try:
            self.setup()
        except Exception as err:  # noqa: BLE001 - reported through the FMI log
            self._fail("bad parameter", err)
        return not self.failed

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self._mode == "terminated":
            self.log(f"{self.instance_name}: DoStep is not allowed after fmi2Terminate", Fmi2Status.error)
            return False
        if self.failed:
            self.log(f"{self.instance_name}: instance failed earlier; terminate it", Fmi2Status.error)
            return False
        try:
            self.step(current_time, step_size)
        except Exception as err:  # noqa: BLE001
            self._fail("doStep failed", err, current_time)
            return False
        return True

    # -- FMU state: the whole internal state, not only the registered variables --
    def _get_fmu_state(self):
        attrs = {k: v for k, v in self.__dict__.items() if k not in _NOT_STATE}
        return copy.deepcopy(attrs, {id(self): self})

    def _set_fmu_state(self, state):
        self.__dict__.update(copy.deepcopy(state, {id(self): self}))


def controller_tables(ctrl) -> tuple[tuple, tuple, tuple]:
    """(PARAMETERS, INPUTS, OUTPUTS) of the FMU of the controller class ``ctrl``: its
    ``parameter_table()`` (the beliefs, then the gains with the values of its gains file), the
    measurements and the reference in, the common outputs and its adapted quantities out (these
    are the model's beliefs once set up: ``initial = calculated``)."""
    from controllers.common import MEASUREMENTS, OUTPUTS, REFERENCES

    return ctrl.parameter_table(), MEASUREMENTS + REFERENCES, OUTPUTS + calculated(ctrl.ADAPTED)


class ControllerSlave(ModelSlave):
    """Adapter for any :class:`controllers.common.Controller` subclass.

    A controller FMU script names the controller class and takes its tables from
    :func:`controller_tables`::

        class SMC(ControllerSlave):
            CONTROLLER = SlidingModeController
            PARAMETERS, INPUTS, OUTPUTS = controller_tables(SlidingModeController)

    and gets the common interface: measured state and reference in, T1..T4, u1..u4, phi_ref,
    theta_ref out, beliefs and gains as parameters (gain defaults from controllers/gains/<NAME>.toml).
    """

    CONTROLLER = None
    SAMPLED = True
    FEEDTHROUGH = True

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        ctrl = cls.CONTROLLER
        if ctrl is None:
            return
        if not cls.PARAMETERS:
            raise TypeError(f"{cls.__name__}: no PARAMETERS; write PARAMETERS, INPUTS, OUTPUTS = "
                            f"controller_tables({ctrl.__name__}) in its FMU script (see fmus/smc_fmu.py)")
        cls.description = " ".join((ctrl.__doc__ or ctrl.NAME).split())

    def setup(self):
        from operator import attrgetter

        from controllers.common import MEASUREMENT_NAMES, OUTPUT_NAMES, REFERENCE_NAMES

        self.model = self.CONTROLLER(self.parameter_values())
        self._read_meas = attrgetter(*MEASUREMENT_NAMES)
        self._read_ref = attrgetter(*REFERENCE_NAMES)
        self._out_names = OUTPUT_NAMES
        self._adapted_names = tuple(a.name for a in self.CONTROLLER.ADAPTED)
        self.__dict__.update(zip(self._adapted_names, self.model.adapted()))

    def step(self, t, dt):
        out = self.model.step(t, dt, self._read_meas(self), self._read_ref(self))
        self.__dict__.update(zip(self._out_names, out))
        if self._adapted_names:
            self.__dict__.update(zip(self._adapted_names, self.model.adapted()))


class TimeSignalSlave(ModelSlave):
    """Adapter for a model whose outputs depend on time only (a schedule, a reference).

    Subclasses implement ``make_model(params)`` and ``signal(t)`` (the output values at t,
    in the order of ``OUTPUTS``). After initialisation the outputs are the signal at the
    experiment's start time; ``doStep(t, h)`` outputs the signal at t, held over [t, t + h).
    """

    SAMPLED = True
    _start_time = 0.0

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        # setup() publishes the signal at the start time, a function of the parameters: calculated
        cls.OUTPUTS = calculated(cls.OUTPUTS)

    def make_model(self, params: dict):  # pragma: no cover - overridden
        raise NotImplementedError

    def signal(self, t: float):  # pragma: no cover - overridden
        raise NotImplementedError

    def setup_experiment(self, start_time, stop_time, tolerance):
        self._start_time = float(start_time)

    def setup(self):
        self.model = self.make_model(self.parameter_values())
        self._signal_names = tuple(o.name for o in self.OUTPUTS)
        self.step(self._start_time, 0.0)

    def step(self, t, dt):
        self.__dict__.update(zip(self._signal_names, self.signal(t)))
