"""Sensor.fmu: thin adapter over plant.sensors.Sensor (one instance per physical sensor)."""
from operator import attrgetter

from quadfmu_slave import ModelSlave

from modelkit.schema import Var, calculated
from plant.quadrotor import OUTPUTS as PLANT_OUTPUTS
from plant.sensors import CHANNELS, PARAMETERS
from plant.sensors import Sensor as SensorModel

_UNITS = {v.name: v.unit for v in PLANT_OUTPUTS}
_DISPLAY = {v.name: v.display_unit for v in PLANT_OUTPUTS}
_OUT_NAMES = tuple(f"{c}_m" for c in CHANNELS)
_READ_INPUTS = attrgetter(*CHANNELS)


class Sensor(ModelSlave):
    """Sampled measurement of the plant state: white Gaussian noise, bias,
    whole-sample latency and fault windows (force, freeze, dropout).

    One sample per doStep: doStep(t, h) samples the inputs as set at t and
    holds the measured outputs over [t, t + h); the sampling rate is the rate
    the host steps the instance at.  Unmeasured channels output 0.  Noise:
    splitmix64(seed) with Box-Muller (plant/noise.py), 16 normals per sample
    in channel order, so the same seed gives bit-identical measurements
    whatever the step sizes.  Angle
    noise default: 2 degrees standard deviation (the paper's 'variance 0.188'
    does not match its '2 degrees').  See plant/sensors.py.
    """

    description = " ".join(__doc__.split())
    MODEL_MODULE = "plant.sensors"   # the C twin: plant/sensors.c
    SAMPLED = True        # one sample per doStep, held: discrete outputs
    FEEDTHROUGH = True    # the sample at t is of the inputs set at t
    PARAMETERS = PARAMETERS
    INPUTS = tuple(Var(c, _UNITS[c], f"true {c} from the plant (sampled at the start of each step)",
                       display_unit=_DISPLAY[c]) for c in CHANNELS)
    # setup() publishes the first sample (of the inputs at initialisation, with its noise): calculated
    OUTPUTS = calculated(tuple(Var(f"{c}_m", _UNITS[c], f"measured {c} (held between samples; 0 if not "
                                   "measured)", display_unit=_DISPLAY[c]) for c in CHANNELS) + (
        Var("valid", "1", "true = every measured channel fresh, false = a dropout fault window is "
            "active (dropped channels hold their last value)", True),))

    def setup(self):
        self.model = SensorModel(self.parameter_values())
        self._publish(self.model.reset([getattr(self, c) for c in CHANNELS]))

    def step(self, t, dt):
        self._publish(self.model.sample(t, _READ_INPUTS(self)))

    def _publish(self, out):
        d = self.__dict__
        d.update(zip(_OUT_NAMES, out))
        d["valid"] = self.model.valid
