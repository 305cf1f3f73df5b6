"""Sampled, noisy, delayed and faulty measurement of the plant's state.

The paper's numerical examples ("Example 3" and the MRAC and adaptive sliding
mode examples) feed the whole state vector back through white Gaussian noise
sampled at 200 Hz; the roll angle fed back to the inner loop is forced to zero
on [5, 9.8] s to mimic a gyroscope fault (Figure 7; Figure 9 has [5, 12] s).
The flight test ("Flight Test") measures position and velocity with a motion
capture system at 250 Hz and attitude and rates with the Pixhawk at about
150 Hz.  One :class:`Sensor` models one such physical sensor; the sampling
rate is not a parameter: every call of :meth:`Sensor.sample` is one sample
(the orchestrator steps the FMU at the sensor's rate).

Channels (fixed order, the plant's output names, see plant.quadrotor.OUTPUTS):
``x y z vx vy vz phi theta psi p q r Omega1 Omega2 Omega3 Omega4`` (indices
0..15), in five groups: position (0-2), velocity (3-5), attitude (6-8), rates
(9-11), rotors (12-15).

Measurement of sample k (taken at time t_k, the start of the step):

    m_k[c] = y(t_k)[c] + bias_g + std_g * n_k[c]         (measured channels)
    m_k[c] = 0                                           (unmeasured channels)
    out_k  = m_{k-d}  (d = delay_samples; out_k = out_init for k < d)
    then fault windows (below) act on out_k at t_k; out_k is held until the
    next sample.

Noise: n_k is row k of one stream of standard normals from
:class:`plant.noise.NormalStream` (splitmix64 seeded with ``seed``, Box-Muller
with the C library's log/sqrt/cos/sin: one specified algorithm, which the C twin
plant/sensors.c computes bit for bit), 16 numbers per sample in channel
order, drawn for every channel whether it is measured or not, so the noise of
a channel does not depend on which other channels are measured, on the noise
levels or on the step sizes: the same seed gives bit-identical measurements.
Rows are generated in blocks of ``BLOCK`` samples (the same stream as one row
at a time).  Give every instance its own seed: different seeds give
independent streams.

The paper's noise level: "variance 0.188, which corresponds to an uncertainty
of 2 degrees in the Euler angles" -- the two figures disagree (a standard
deviation of 2 degrees is 0.0349 rad, variance 0.00122 rad^2; variance 0.188
rad^2 would be a standard deviation of 24.8 degrees).  The project uses a
standard deviation of 2 degrees on the angles (and 2 degrees/s on the rates).

Fault windows (up to ``N_FAULT_WINDOWS``), each on one measured channel, active
for start <= t_k <= end (times within ``TIME_TOL`` of an endpoint count as on
it, so hosts that accumulate floating-point time still hit the endpoints):

* mode 0, force:   the channel outputs ``value`` (the paper's roll = 0);
* mode 1, freeze:  the channel outputs the value it published at the last
  sample before the window (a stuck sensor; nothing tells the reader);
* mode 2, dropout: no new data: the channel holds the value it published at
  the last sample before the window, and the output ``valid`` is false while any
  dropout window is active (a reader can tell stale data from fresh data;
  NaN is never output).
Windows are applied in order 1..N; a later window on the same channel
overrides an earlier one where both are active.

Initial output (at initialisation, before the first sample): the inputs as set
then plus bias, without noise (no random number is consumed); unmeasured
channels 0.  With a delay of d samples, the first d samples output this value.
"""
from __future__ import annotations

import math

from plant.noise import NormalStream
from modelkit.schema import Codes, bounded, checked, finite_inputs, integer, merged, table

CHANNELS = ("x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r",
            "Omega1", "Omega2", "Omega3", "Omega4")
N_CHANNELS = len(CHANNELS)
# group name, channel indices, unit, default noise standard deviation, why
GROUPS = (
    ("position", (0, 1, 2), "m", 0.01, "1 cm: motion capture (Vicon) class position fix"),
    ("velocity", (3, 4, 5), "m/s", 0.02, "2 cm/s: differentiated motion-capture position"),
    ("attitude", (6, 7, 8), "rad", math.radians(2.0), "2 degrees, the paper's figure"),
    ("rates", (9, 10, 11), "rad/s", math.radians(2.0), "2 degrees/s, same level as the angles"),
    ("rotors", (12, 13, 14, 15), "rad/s", 1.0, "1 rad/s, about 0.2 % of hover speed (~520 rad/s)"),
)
N_FAULT_WINDOWS = 3
FAULT_FORCE, FAULT_FREEZE, FAULT_DROPOUT = 0, 1, 2
BLOCK = 1024          # samples of noise generated at a time
TIME_TOL = 1e-9       # s, fault-window endpoint tolerance
MAX_SEED = 2 ** 31 - 1   # seeds are FMI Integers (32 bit)
MAX_DELAY = 1000      # samples of latency (the C twin's delay line is fixed memory: 1000 x 16 doubles)


class SensorChannel(Codes):
    """A channel of the sensor (the plant's output it measures), or none."""
    none = -1
    x = 0
    y = 1
    z = 2
    vx = 3
    vy = 4
    vz = 5
    phi = 6
    theta = 7
    psi = 8
    p = 9
    q = 10
    r = 11
    Omega1 = 12
    Omega2 = 13
    Omega3 = 14
    Omega4 = 15


class SensorFaultMode(Codes):
    """What a sensor fault window does to its channel."""
    force = FAULT_FORCE
    freeze = FAULT_FREEZE
    dropout = FAULT_DROPOUT


assert tuple(c.name for c in SensorChannel)[1:] == CHANNELS


def _parameter_table():
    rows = [("seed", "1", "noise seed: an integer 0..2^31-1; the same seed gives bit-identical noise; "
             "give each instance its own", 1)]
    for g, idx, unit, std, why in GROUPS:
        names = " ".join(CHANNELS[i] for i in idx)
        rows.append((f"measure_{g}", "1", f"true = measure {names}, false = not (outputs 0)", True))
    for g, idx, unit, std, why in GROUPS:
        extra = (" (the paper's 'variance 0.188' contradicts its '2 degrees': 2 degrees is used)"
                 if g == "attitude" else "")
        rows.append((f"noise_{g}", unit, f"standard deviation of white Gaussian noise on {g}, "
                     f">= 0; default {why}{extra}", std))
    for g, idx, unit, std, why in GROUPS:
        rows.append((f"bias_{g}", unit, f"constant bias added to every {g} channel", 0.0))
    rows.append(("delay_samples", "1", f"latency: whole number of samples 0..{MAX_DELAY}; the output at "
                 "sample k is the measurement taken at sample k-d", 0))
    for i in range(1, N_FAULT_WINDOWS + 1):
        rows += [
            (f"fault{i}_channel", "1", "channel index 0..15 in the order " + " ".join(CHANNELS)
             + " (6 = phi); -1 = no window", SensorChannel.none),
            (f"fault{i}_mode", "1", "0 = force to fault_value, 1 = freeze at last value, "
             "2 = dropout (hold last value, valid = false)", SensorFaultMode.force),
            (f"fault{i}_value", "1", "value output in mode 0 (in the channel's unit)", 0.0),
            (f"fault{i}_start", "s", "window start: active for start <= t <= end", 0.0),
            (f"fault{i}_end", "s", "window end (>= start)", 0.0),
        ]
    return bounded(rows, {"seed": (0, MAX_SEED), "delay_samples": (0, MAX_DELAY),
                          **{f"noise_{g[0]}": (0.0, None) for g in GROUPS}})


PARAMETERS = _parameter_table()   # (name, unit, description, default)


def default_parameters() -> dict[str, float]:
    return {v.name: v.start for v in PARAMETERS}


class Sensor:
    """One physical sensor: see the module docstring for the semantics.

    ``params``: a dict with the names of :data:`PARAMETERS` (missing names take
    their defaults).  Raises ValueError naming the parameter and value.
    """

    def __init__(self, params: dict | None = None):
        p = merged(PARAMETERS, params, "sensor")
        self.seed = integer(p, "seed", 0, MAX_SEED)
        self.delay = integer(p, "delay_samples", 0, MAX_DELAY)
        std = [0.0] * N_CHANNELS
        bias = [0.0] * N_CHANNELS
        measured = []
        for g, idx, _, _, _ in GROUPS:
            on = p[f"measure_{g}"]   # a bool (merged)
            s = checked(p, f"noise_{g}", nonneg=True)   # a standard deviation
            b = checked(p, f"bias_{g}")
            for c in idx:
                std[c], bias[c] = s, b
                if on:
                    measured.append(c)
        self.measured = tuple(sorted(measured))
        self._ch = tuple((c, bias[c], std[c]) for c in self.measured)
        windows = []
        for i in range(1, N_FAULT_WINDOWS + 1):
            ch = integer(p, f"fault{i}_channel", -1, N_CHANNELS - 1)
            if ch < 0:
                continue
            if ch not in self.measured:
                raise ValueError(f"fault{i}_channel = {p[f'fault{i}_channel']!r}: channel "
                                 f"{CHANNELS[ch]} is not measured by this sensor")
            mode = integer(p, f"fault{i}_mode", 0, 2)
            value = checked(p, f"fault{i}_value")
            start, end = checked(p, f"fault{i}_start"), checked(p, f"fault{i}_end")
            if end < start:
                raise ValueError(f"fault{i}_end = {end!r}: the window ends before its start "
                                 f"fault{i}_start = {start!r}")
            # [channel, mode, value, lo, hi, active at previous sample, held value]
            windows.append([ch, mode, value, start - TIME_TOL, end + TIME_TOL, False, 0.0])
        self._windows = windows
        self._noise = NormalStream(self.seed, N_CHANNELS, BLOCK)
        self.samples = 0
        self.valid = True
        self.reset([0.0] * N_CHANNELS)

    def reset(self, y) -> list[float]:
        """Initial output for the true values ``y`` (16 floats): y + bias, no
        noise, 0 on unmeasured channels; fills the delay line with it."""
        out = [0.0] * N_CHANNELS
        for c, b, _ in self._ch:
            out[c] = y[c] + b
        self._last = out
        self._line = [list(out) for _ in range(self.delay)]
        self._head = 0
        self.valid = True
        return list(out)

    def sample(self, t: float, y) -> list[float]:
        """One sample at time ``t`` of the true values ``y`` (16 floats in
        :data:`CHANNELS` order): returns the 16 published values (held until
        the next sample); ``self.valid`` is False while a dropout is active.
        A non-finite true value raises ValueError naming the input (as the
        controllers do); the sensor's state is then unchanged."""
        finite_inputs(CHANNELS, y, t)
        n = self._noise.row()
        self.samples += 1
        m = [0.0] * N_CHANNELS
        for c, b, s in self._ch:
            m[c] = y[c] + b + s * n[c]
        if self.delay:
            h = self._head
            m, self._line[h] = self._line[h], m
            self._head = h + 1 if h + 1 < self.delay else 0
        if self._windows:
            last = self._last
            valid = True
            for w in self._windows:
                if w[3] <= t <= w[4]:
                    ch = w[0]
                    if not w[5]:
                        w[5] = True
                        w[6] = last[ch]
                    if w[1] == FAULT_FORCE:
                        m[ch] = w[2]
                    else:
                        m[ch] = w[6]
                        if w[1] == FAULT_DROPOUT:
                            valid = False
                else:
                    w[5] = False
            self.valid = valid
        self._last = m
        return m
