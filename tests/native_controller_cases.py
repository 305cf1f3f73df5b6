"""Twin cases of the controller twins (controllers/*.c) for tests/fmus/test_native.py: each native
controller against its Python model on the inputs recorded from real closed loops (the Python
controller flying the Python plant through the noisy sensor, quadfmu/closed_loop.py), every
output at every step.  A case is (parameters, stop, step, inputs) where inputs(times) returns
{input name: recorded column}; recordings are made once per session, when first used."""
from __future__ import annotations

from functools import lru_cache

from controllers.common import MEASUREMENT_NAMES, REFERENCE_NAMES

from controllers.trajectories import make_trajectory
from plant.sensors import Sensor
from quadfmu.closed_loop import run_closed_loop

# the flight test of scenarios/flight_test_*.toml: 1.38 kg with a 0.364 kg payload dropped at
# 17 s, believed 0.91 kg; take-off, hold, the drop (0-25 s of the 80 s mission)
FLIGHT_BELIEFS = {"mass_hat": 0.91, "Ixx_hat": 0.0075, "Iyy_hat": 0.0075, "Izz_hat": 0.013}
FLIGHT = dict(trajectory={"trajectory": 3},
              plant_params={"mass": 1.38, "payload_mass": 0.364, "payload_drop_time": 17.0,
                            "ground_contact": 1.0})
# the spiral with biased beliefs (scenarios/spiral_*_rollfault.toml): the roll fed back forced to
# 0 on [5, 9.8] s, rotor 1 at 75 % from 12 s
SPIRAL_BELIEFS = {"mass_hat": 0.9, "Ixx_hat": 0.01599, "Iyy_hat": 0.01599, "Izz_hat": 0.02912}
SPIRAL_FAULTS = dict(trajectory={"trajectory": 1},
                     sensor_params={"seed": 7, "fault1_channel": 6, "fault1_mode": 0, "fault1_value": 0.0,
                                    "fault1_start": 5.0, "fault1_end": 9.8},
                     eta=lambda t: (0.75 if t >= 12.0 else 1.0, 1.0, 1.0, 1.0))
LOOPS = {"flight": FLIGHT, "spiral_faults": SPIRAL_FAULTS, "spiral": dict(trajectory={"trajectory": 1})}


def _controller_class(fmu_name: str):
    from native_support import TWINS

    for _, cls, _ in TWINS:
        if cls.__name__ == fmu_name:
            return cls.CONTROLLER
    raise KeyError(fmu_name)


@lru_cache(maxsize=None)
def _recording(fmu_name: str, params: tuple, loop: str, stop: float, h: float):
    loop = LOOPS[loop]
    traj = make_trajectory(loop["trajectory"])
    res = run_closed_loop(_controller_class(fmu_name)(dict(params)), lambda t: traj.at(t)[:12], stop, h,
                          plant_params=loop.get("plant_params"), eta=loop.get("eta"),
                          sensor=Sensor(loop.get("sensor_params")))
    assert len(res["t"]) == round(stop / h), f"{fmu_name}: the closed loop stopped early"
    cols = {n: [float(x) for x in res["meas"][:, i]] for i, n in enumerate(MEASUREMENT_NAMES)}
    cols.update({n: [float(x) for x in res["ref"][:, i]] for i, n in enumerate(REFERENCE_NAMES)})
    return cols


def case(fmu_name: str, params: dict, loop: str, stop: float, h: float = 0.005):
    """A twin case flown on closed loop ``loop`` (LOOPS) for ``stop`` s at step h."""
    key = tuple(sorted(params.items()))
    return (params, stop, h, lambda times: _recording(fmu_name, key, loop, stop, h))


CONTROLLER_TWIN_CASES = {
    "SMC": [
        case("SMC", FLIGHT_BELIEFS, "flight", 25.0),
        case("SMC", SPIRAL_BELIEFS, "spiral_faults", 15.0),
        case("SMC", {**SPIRAL_BELIEFS, "switching": 0.0}, "spiral", 6.0, 0.004),   # sign: chattering
    ],
    "PID": [
        case("PID", FLIGHT_BELIEFS, "flight", 25.0),
        # the derivative terms on (filtered finite differences, tau_d) and the integrators clamped
        case("PID", {**SPIRAL_BELIEFS, "Kd_vxy": 0.05, "Kd_vz": 0.1, "Kd_rate_rp": 0.02, "Kd_rate_yaw": 0.01,
                     "I_lim_vz": 1.0, "I_lim_rate": 0.5}, "spiral_faults", 15.0),
    ],
}
CONTROLLER_TWIN_CASES["SMC"].append(   # phi_ref', theta_ref' from the outer loop's derivative
    case("SMC", {**SPIRAL_BELIEFS, "ref_rates": 1.0}, "spiral_faults", 15.0))
CONTROLLER_TWIN_CASES.update({
    "MRAC": [
        case("MRAC", FLIGHT_BELIEFS, "flight", 25.0),                       # shipped gains: projection on
        # reference rates on, leakage (the general RK4 path) with projection, bounds tight enough to act
        case("MRAC", {**SPIRAL_BELIEFS, "ref_rates": 1.0, "sigma_mod": 0.2, "Pi_Phi_1_max_z": 1.0,
                      "Pi_Phi_max": 0.05}, "spiral_faults", 15.0),
        case("MRAC", {**SPIRAL_BELIEFS, "projection": 0.0}, "spiral", 15.0, 0.004),   # the paper's (33)
        # shipped gains through the roll fault: the rotors saturate when the roll returns at 9.8 s
        # (the prioritised allocation's clamps act; tests/models/test_allocation.py)
        case("MRAC", SPIRAL_BELIEFS, "spiral_faults", 11.0),
    ],
    "ASMC": [
        case("ASMC", FLIGHT_BELIEFS, "flight", 25.0),                       # shipped gains: projection, ref rates
        # leakage; the weight fed forward with the constant regressor of z (weight_regressor = 0)
        case("ASMC", {**SPIRAL_BELIEFS, "projection": 0.0, "sigma_mod": 0.5, "weight_regressor": 0.0,
                      "Gamma_eta_11": 10.0, "gamma_0_z": 2.7}, "spiral_faults", 15.0),
        # unbounded with Pi_1(t0) = 0 and coupled Gamma_eta entries (the paper's initialisation)
        case("ASMC", {**SPIRAL_BELIEFS, "projection": 0.0, "init_beliefs": 0.0, "ref_rates": 0.0,
                      "Gamma_eta_12": 0.001, "Gamma_eta_21": 0.001}, "spiral", 8.0, 0.004),
    ],
})
CONTROLLER_BAD_PARAMETER = {
    "SMC": ({"k_u3": 1.0}, "k_u3 = 1.0: (21)-(22) need k_i in [0, 1)"),
    "PID": ({"tau_d": 0.0}, "tau_d = 0.0: the derivative filter time constant must be > 0"),
    "MRAC": ({"Aref_phi_i": 1.0e4}, "Aref_phi_p, Aref_phi_d, Aref_phi_i = (240.0, 24.5, 10000.0): A_ref of channel "
                                   "phi is not Hurwitz; need a_d > 0, a_i > 0, a_p a_d > a_i"),
    "ASMC": ({"Gamma_eta_12": 1.0, "Gamma_eta_21": 1.0},
             "Gamma_eta_11..Gamma_eta_44: Gamma_eta is not positive definite (Cholesky pivot 2 = "
             "-9.085909090909093 <= 0)"),
}
