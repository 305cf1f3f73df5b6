"""Writes the shipped scenario files from one description (run: python scenarios/generate.py).

The paper's experiments share most of their structure; keeping the common parts
here (one place) and writing plain TOML files means every scenario can still be
read, edited and run alone with `quadfmu run scenarios/<file>.toml`.
`tests/quadfmu/test_scenarios.py` checks that the shipped files equal what this script writes.

Choices (documented in scenarios/README.md):
* controllers' beliefs in the numerical examples: mass -25 %, inertia +30 % (the paper
  treats them as unknown and prints no figures); flight test: the paper's 0.91 kg,
  Ixx = Iyy = 0.0075, Izz = 0.013 kg m^2.
* the faulty propeller is rotor 1 (the paper does not say which).
* SMC spiral (Figures 3-5): 75 % from 17 s, as the text says (the caption says 20 s);
  Table 1 / Figure 11: 75 % from 20 s for every controller, as the text says.
* MRAC and ASMC: roll fed back forced to 0 on [5, 9.8] s (the text; Figure 9's caption
  says [5, 12] s for ASMC), 50 % from 20 s.
* Flight test: motion capture at 250 Hz (position and velocity) over a Wi-Fi-like link of
  20 ms delay with 10 ms bounded jitter, in order (order = "fifo": a late sample holds back the
  ones behind it); attitude and rates at
  150 Hz; controller at 200 Hz.
"""
from __future__ import annotations

from pathlib import Path

from plant.vehicles import load_vehicle
from quadfmu.components import controller_fmus

HERE = Path(__file__).parent
DEG = 0.017453292519943295

F450 = load_vehicle("f450")   # the plant's default vehicle (plant/vehicles/f450.toml)
BIASED = {"mass_hat": round(0.75 * F450["mass"], 6), "Ixx_hat": round(1.3 * F450["Ixx"], 6),
          "Iyy_hat": round(1.3 * F450["Iyy"], 6), "Izz_hat": round(1.3 * F450["Izz"], 6)}
FLIGHT_TEST_BELIEFS = {"mass_hat": 0.91, "Ixx_hat": 0.0075, "Iyy_hat": 0.0075, "Izz_hat": 0.013}
# every controller found in controllers/ with its FMU (quadfmu.components): NAME -> FMU model name
CONTROLLER_FMUS = controller_fmus()
VARIANTS = {"smc_sign": "smc"}   # scenario key -> its controller (the classical sign law: switching = 0)
CONTROLLERS = {**CONTROLLER_FMUS, **{k: CONTROLLER_FMUS[c] for k, c in VARIANTS.items()}}
# the label in meta.controller (plots, sweep summaries); a new controller: its FMU's name
LABEL = {**CONTROLLERS, "smc": "SMC (boundary layer)", "smc_sign": "SMC (sign)"}

# What each instance records: what quadfmu/analysis.py and quadfmu plot read, plus a little context
# (the CSV text is a third of a run's cost; set `record = "*"` in a copy to record every output).
REC_TRAJ = ["x_ref", "y_ref", "z_ref", "psi_ref"]
REC_CTRL = ["T1", "T2", "T3", "T4", "u1", "u2", "u3", "u4", "phi_ref", "theta_ref"]
# the flight test also records what the adaptation does (the adaptive controllers' extra outputs)
REC_ADAPTED = {"asmc": ["Pi1_11", "Pi1_22", "Pi1_33", "Pi1_44", "mass_est", "d_z", "d_phi", "d_theta", "d_psi"],
               "mrac": ["Pix_z_p", "Pix_phi_p", "PiPhi_z_1", "PiPhi_phi_1", "PiPhi_theta_1",
                        "mass_est", "Ixx_est", "Iyy_est", "Izz_est"]}
REC_FAULTS = ["eta1", "eta2", "eta3", "eta4"]
REC_POS = ["x_m", "y_m", "z_m"]
REC_ATT = ["phi_m", "theta_m", "psi_m"]
REC_PLANT = ["x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "m_total"]

STOP_WHEN = [
    # the plant's ground plane holds the vehicle at Z = 0: back on the ground after 5 s is a crash
    # (both references are well above ground by then)
    {"expr": "plant.z > -0.01", "after": 5.0, "status": "crashed", "message": "hit the ground after take-off"},
    {"expr": "abs(plant.phi) > 1.3963 or abs(plant.theta) > 1.3963", "status": "crashed",
     "message": "roll or pitch beyond 80 degrees"},
]


def _val(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, list):
        return "[" + ", ".join(_val(x) for x in v) + "]"
    return repr(v)


def _ctrl_params(key: str, beliefs: dict) -> dict:
    p = dict(beliefs)
    if key == "smc_sign":
        p["switching"] = 0
    elif key == "smc":
        p["switching"] = 1
    return p


def spiral(key: str, name: str, description: str, *, eff: float = 0.75, fault_time: float = 20.0,
           roll_fault: bool = False, stop: float = 60.0, seed: int = 1) -> dict:
    """The numerical examples: whole state fed back through one 200 Hz sensor."""
    sensor = {"seed": seed}
    if roll_fault:
        sensor.update({"fault1_channel": 6, "fault1_mode": 0, "fault1_value": 0.0,
                       "fault1_start": 5.0, "fault1_end": 9.8})
    return {
        "name": name, "description": description, "stop": stop, "seed": seed,
        "meta": {"controller": LABEL[key], "experiment": name, "fault_time": fault_time,
                 "efficiency": eff, "roll_fault": roll_fault},
        "instances": {
            "traj": {"fmu": "../build/fmus/Trajectory.fmu", "rate": 200, "record": REC_TRAJ,
                     "parameters": {"trajectory": 1}},
            "sensor": {"fmu": "../build/fmus/Sensor.fmu", "rate": 200, "record": REC_POS + REC_ATT,
                       "parameters": sensor},
            "ctrl": {"fmu": f"../build/fmus/{CONTROLLERS[key]}.fmu", "rate": 200, "record": REC_CTRL,
                     "parameters": _ctrl_params(key, BIASED)},
            "faults": {"fmu": "../build/fmus/Faults.fmu", "rate": 200, "record": REC_FAULTS,
                       "parameters": {"fault1_rotor": 1, "fault1_start": fault_time,
                                      "fault1_efficiency": eff}},
            "plant": {"fmu": "../build/fmus/QuadrotorPlant.fmu", "continuous": True,
                      "record": REC_PLANT},
        },
        "connections": [
            ("plant", "sensor", "*"), ("sensor", "ctrl", "*"), ("traj", "ctrl", "*"),
            ("ctrl", "plant", "*"), ("faults", "plant", "*")],
        "stop_when": STOP_WHEN,
    }


def flight_test(key: str, seed: int = 1) -> dict:
    """The flight test in simulation: mocap 250 Hz over Wi-Fi, attitude 150 Hz, payload drop."""
    pos = ["x_m", "y_m", "z_m", "vx_m", "vy_m", "vz_m"]
    att = ["phi_m", "theta_m", "psi_m", "p_m", "q_m", "r_m", "Omega1_m", "Omega2_m", "Omega3_m", "Omega4_m"]
    return {
        "name": f"flight_test_{key}",
        "description": f"{LABEL[key]}: the paper's flight test in simulation (1.380 kg with a 0.364 kg "
                       "payload dropped at 17 s, unknown to the controller; mocap 250 Hz over a 20 ms "
                       "+ 0..10 ms link, attitude 150 Hz; take off to 2 m, descend to 1 m, 1.5 m circle "
                       "at 1 m/s; one motor at 50 % from 58 s)",
        "stop": 80.0, "seed": seed,
        "meta": {"controller": LABEL[key], "experiment": "flight_test", "drop_time": 17.0, "hold_end": 25.0,
                 "fault_time": 58.0, "efficiency": 0.5},
        "instances": {
            "traj": {"fmu": "../build/fmus/Trajectory.fmu", "rate": 200, "record": REC_TRAJ,
                     "parameters": {"trajectory": 3}},
            "mocap": {"fmu": "../build/fmus/Sensor.fmu", "rate": 250, "record": REC_POS,
                      "parameters": {"seed": seed, "measure_attitude": False, "measure_rates": False,
                                     "measure_rotors": False}},
            "attitude": {"fmu": "../build/fmus/Sensor.fmu", "rate": 150, "record": REC_ATT,
                         "parameters": {"seed": seed + 1000, "measure_position": False, "measure_velocity": False}},
            "ctrl": {"fmu": f"../build/fmus/{CONTROLLERS[key]}.fmu", "rate": 200,
                     "record": REC_CTRL + REC_ADAPTED.get(key, []),
                     "parameters": _ctrl_params(key, FLIGHT_TEST_BELIEFS)},
            "faults": {"fmu": "../build/fmus/Faults.fmu", "rate": 200, "record": REC_FAULTS,
                       "parameters": {"fault1_rotor": 1, "fault1_start": 58.0, "fault1_efficiency": 0.5}},
            "plant": {"fmu": "../build/fmus/QuadrotorPlant.fmu", "continuous": True,
                      "parameters": {"mass": 1.38, "payload_mass": 0.364, "payload_drop_time": 17.0},
                      "record": REC_PLANT},
        },
        "connections": [
            ("plant", "mocap", "*"), ("plant", "attitude", "*"),
            ("mocap", "ctrl", pos, 0.02, 0.01, "fifo"), ("attitude", "ctrl", att),
            ("traj", "ctrl", "*"), ("ctrl", "plant", "*"), ("faults", "plant", "*")],
        "stop_when": STOP_WHEN,
    }


def hover(seed: int = 1) -> dict:
    s = spiral("asmc", "hover", "ASMC holds a 1 m hover with noise (biased estimates, no fault)",
               stop=20.0, seed=seed)
    s["instances"]["traj"]["parameters"] = {"trajectory": 0, "hover_altitude": 1.0}
    s["instances"]["faults"]["parameters"] = {}
    s["meta"] = {"controller": "ASMC", "experiment": "hover"}
    return s


def to_toml(s: dict) -> str:
    lines = ["# Generated by scenarios/generate.py: edit there, or copy this file and edit the copy.",
             f"name = {_val(s['name'])}", f"description = {_val(s['description'])}",
             "start = 0.0", f"stop = {_val(s['stop'])}", 'algorithm = "gauss-seidel"',
             f"seed = {s['seed']}", "", "[meta]"]
    lines += [f"{k} = {_val(v)}" for k, v in s["meta"].items()]
    for name, inst in s["instances"].items():
        lines += ["", f"[instances.{name}]", f"fmu = {_val(inst['fmu'])}"]
        if inst.get("continuous"):
            lines.append("continuous = true")
        else:
            lines.append(f"rate = {inst['rate']}")
        if "record" in inst:
            lines.append(f"record = {_val(inst['record'])}")
        if inst.get("parameters"):
            lines += ["", f"[instances.{name}.parameters]"]
            lines += [f"{k} = {_val(v)}" for k, v in inst["parameters"].items()]
    for c in s["connections"]:
        src, dst, vars_ = c[:3]
        lines += ["", "[[connections]]", f"from = {_val(src)}", f"to = {_val(dst)}", f"vars = {_val(vars_)}"]
        if len(c) > 3:
            lines.append(f"delay = {c[3]}")
        if len(c) > 4:
            lines.append(f"jitter = {c[4]}")
        if len(c) > 5:
            # a late sample holds back the ones behind it (the ordering these runs always had)
            lines.append(f"order = {_val(c[5])}")
    for st in s["stop_when"]:
        lines += ["", "[[stop_when]]"] + [f"{k} = {_val(v)}" for k, v in st.items()]
    return "\n".join(lines) + "\n"


def all_scenarios() -> dict[str, dict]:
    out = {"hover": hover()}
    out["spiral_smc_sign"] = spiral("smc_sign", "spiral_smc_sign",
                                    "Figures 3-5: classical (sign) SMC on the spiral, noise, rotor 1 at 75 % from 17 s",
                                    fault_time=17.0)
    out["spiral_smc"] = spiral("smc", "spiral_smc",
                               "Figures 3-5 with the boundary-layer SMC: spiral, noise, rotor 1 at 75 % from 17 s",
                               fault_time=17.0)
    for key, stem in (("smc_sign", "spiral_smc_sign_rollfault"), ("smc", "spiral_smc_rollfault")):
        out[stem] = spiral(key, stem, f"{LABEL[key]} with the roll fed back to the inner loop forced to 0 on "
                                      "[5, 9.8] s (the paper: it crashed); no propeller fault",
                           eff=1.0, roll_fault=True)
    for key in CONTROLLER_FMUS:
        out[f"spiral_{key}_faults"] = spiral(
            key, f"spiral_{key}_faults",
            f"{LABEL[key]} on the spiral: roll fed back forced to 0 on [5, 9.8] s, rotor 1 at 50 % from 20 s, noise",
            eff=0.5, roll_fault=True)
    for key in (*VARIANTS, *CONTROLLER_FMUS):
        out[f"table1_{key}"] = spiral(key, f"table1_{key}",
                                      f"Table 1 / Figure 11: {LABEL[key]} on the spiral, rotor 1 at 75 % from 20 s, noise")
    for key in CONTROLLER_FMUS:
        out[f"flight_test_{key}"] = flight_test(key)
    return out


def main() -> None:
    for name, s in all_scenarios().items():
        (HERE / f"{name}.toml").write_text(to_toml(s))
        print(f"wrote scenarios/{name}.toml")


if __name__ == "__main__":
    main()
