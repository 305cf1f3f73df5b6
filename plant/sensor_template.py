"""Template of a sensor model: copy this file to start a new sensor.

A working, deliberately small sensor (an altimeter: the plant's altitude -z with a bias and
seeded white Gaussian noise) that shows every part of the contract; ``tests/fmus/test_components.py``
runs :data:`FMU_SCRIPT` against the adapter contract.  It is not one of the project's FMUs
(no ``fmus/*_fmu.py``), so ``quadfmu build`` does not build it.

To add a sensor ``my_sensor``:

1. ``cp plant/sensor_template.py plant/my_sensor.py``; rename the model class, declare its
   ``PARAMETERS``, ``INPUTS`` and ``OUTPUTS`` as :class:`modelkit.schema.Var` rows (SI units
   known to ``quadfmu.model_description.BASE_UNITS``; "1" for dimensionless), write the model:
   plain Python, testable without FMI; bad parameters raise ValueError naming the parameter.
2. The FMU script: write :data:`FMU_SCRIPT` (with your names) to ``fmus/my_sensor_fmu.py``.
   The adapter class gives the FMU its name (``build/fmus/Altimeter.fmu``) and must not reuse
   the model's name (the script imports the model).  Add ``MODEL_MODULE = "plant.my_sensor"``
   and write the C twin ``plant/my_sensor.c`` (fmus/c/README.md "How to add a model"; the noise
   stream in C is in ``plant/sensors.c``); ``tests/fmus/test_components.py`` fails for an FMU
   without one.
3. Tests of the model in ``tests/models/test_my_sensor.py``; ``tests/fmus/test_components.py`` picks the
   FMU script up by itself (units, table shape, C twin, finite outputs at hover: an input it
   has no hover value for is named in the failure; add it to ``hover_inputs()`` there); a twin
   case in ``tests/fmus/test_native.py`` (``TWIN_CASES``).
4. ``quadfmu build``; a scenario connects it: ``[[connections]] from = "plant.z" to = "alt.z"``
   (scenarios/README.md "Your own scenario").

Timing (fmus/README.md): one sample per ``doStep(t, h)``: the inputs as set at t, the
output held over [t, t + h); the sampling rate is the rate the host steps the instance at.
"""
from __future__ import annotations

from plant.noise import NormalStream
from modelkit.schema import Var, checked, integer, merged

MAX_SEED = 2 ** 31 - 1   # seeds are FMI Integers (an int start: modelkit.schema.fmi_type)

PARAMETERS = (
    Var("seed", "1", "noise seed: an integer 0..2^31-1; the same seed gives the same noise", 1),
    Var("noise_altitude", "m", "standard deviation of the white Gaussian noise, >= 0", 0.05),
    Var("bias_altitude", "m", "constant bias added to the altitude", 0.0),
)
INPUTS = (Var("z", "m", "true position Z of the plant (Z down: altitude = -z)"),)
OUTPUTS = (Var("altitude_m", "m", "measured altitude: -z + bias + noise, held between samples"),)

# What to write to fmus/<name>_fmu.py (tests/fmus/test_components.py runs this very text).
FMU_SCRIPT = '''\
"""Altimeter.fmu: thin adapter over plant.sensor_template.TemplateAltimeter."""
from quadfmu_slave import ModelSlave

from plant.sensor_template import INPUTS, OUTPUTS, PARAMETERS, TemplateAltimeter


class Altimeter(ModelSlave):
    """Measured altitude: the plant's -z plus a bias and seeded white Gaussian noise;
    doStep(t, h) samples z at t and holds the output over [t, t + h)."""

    description = " ".join(__doc__.split())
    PARAMETERS = PARAMETERS
    INPUTS = INPUTS
    OUTPUTS = OUTPUTS

    def setup(self):
        self.model = TemplateAltimeter(self.parameter_values())
        self.altitude_m = self.model.reset(self.z)

    def step(self, t, dt):
        self.altitude_m = self.model.sample(t, self.z)
'''


class TemplateAltimeter:
    """altitude_m = -z + bias_altitude + noise_altitude n_k, n_k standard normals from
    :class:`plant.noise.NormalStream` (the specified generator a C twin can match bit for
    bit), the first of each row of two, one row per sample (same seed: same measurements)."""

    def __init__(self, params: dict | None = None):
        p = merged(PARAMETERS, params, "altimeter")
        self.seed = integer(p, "seed", 0, MAX_SEED)
        self.std = checked(p, "noise_altitude", nonneg=True)
        self.bias = checked(p, "bias_altitude")
        self._noise = NormalStream(self.seed, 2)

    def reset(self, z: float) -> float:
        """The output before the first sample: no noise (no random number drawn)."""
        return -z + self.bias

    def sample(self, t: float, z: float) -> float:
        """One sample at time t of the true z."""
        return -z + self.bias + self.std * self._noise.row()[0]
