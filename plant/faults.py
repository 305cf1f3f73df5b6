"""Loss of propeller efficiency: the schedule of eta_1..eta_4 in (7).

The plant delivers T_i = eta_i k Omega_i^2 (plant.quadrotor, (7)); this module
only says how eta_i varies in time.  The paper's cases: one propeller at 75 %
from t = 17 s or 20 s (SMC, Figure 3 and Figure 11), at 50 % from t = 20 s
(MRAC and adaptive sliding mode control, Figures 6 and 9), and in the flight
test one motor at 50 % from t = 58 s ("Flight Test", Figure 14).

Up to ``N_FAULTS`` faults, fault i on rotor ``fault{i}_rotor`` (1..4; 0 = none):

    f_i(t) = 1                                       t < start
           = 1 + (e - 1) (t - start) / ramp          start <= t < start + ramp
           = e                                       t >= start + ramp

(ramp = 0: a step at t = start, i.e. f_i(start) = e.)  Several faults on the
same rotor multiply: eta_r(t) = prod_{i on r} f_i(t), as independent losses
do (a propeller at 80 % driven by a motor at 50 % delivers 40 %); the result
stays in [0, 1].  Times within ``TIME_TOL`` of ``start`` count as reached.

The fault FMU is stepped like any discrete component: ``efficiencies(t)`` at
the start of a step is held over the step, so a ramp reaches the plant as a
staircase at the FMU's rate.
"""
from __future__ import annotations

from modelkit.schema import Codes, bounded, checked, integer, merged, table

N_FAULTS = 3
TIME_TOL = 1e-9


class Rotor(Codes):
    """The rotor a fault acts on, or none."""
    none = 0
    rotor1 = 1
    rotor2 = 2
    rotor3 = 3
    rotor4 = 4


def _parameter_table():
    rows = []
    for i in range(1, N_FAULTS + 1):
        rows += [
            (f"fault{i}_rotor", "1", "rotor 1..4 that loses efficiency; 0 = no fault", Rotor.none),
            (f"fault{i}_start", "s", "time the loss begins", 20.0),
            (f"fault{i}_efficiency", "1", "final efficiency in [0, 1] (0.5 = 50 %)", 0.5),
            (f"fault{i}_ramp", "s", "duration of a linear ramp from 1 to the final efficiency; "
             "0 = step", 0.0),
        ]
    return bounded(rows, {n: r for i in range(1, N_FAULTS + 1)
                          for n, r in ((f"fault{i}_efficiency", (0.0, 1.0)), (f"fault{i}_ramp", (0.0, None)))})


PARAMETERS = _parameter_table()   # (name, unit, description, default)
OUTPUTS = bounded(((f"eta{r}", "1", f"efficiency eta_{r} of rotor {r} in (7), T_{r} = eta_{r} k Omega_{r}^2 "
                    f"(1 = healthy), to the plant's eta{r}", 1.0) for r in range(1, 5)),
                  {f"eta{r}": (0.0, 1.0) for r in range(1, 5)})


def default_parameters() -> dict[str, float]:
    return {v.name: v.start for v in PARAMETERS}


class RotorFaults:
    """Efficiency schedule of the four rotors (module docstring)."""

    def __init__(self, params: dict | None = None):
        p = merged(PARAMETERS, params, "fault")
        faults = []
        for i in range(1, N_FAULTS + 1):
            rotor = integer(p, f"fault{i}_rotor", 0, 4)          # 0 = none
            start, ramp = checked(p, f"fault{i}_start"), checked(p, f"fault{i}_ramp", nonneg=True)
            eff = p[f"fault{i}_efficiency"]
            if not (0.0 <= eff <= 1.0):
                raise ValueError(f"fault{i}_efficiency = {eff!r}: must be in [0, 1]")
            if rotor:
                faults.append((rotor - 1, start - TIME_TOL, eff, ramp, start))
        self.faults = tuple(faults)

    def efficiencies(self, t: float) -> list[float]:
        """[eta1, eta2, eta3, eta4] at time t."""
        eta = [1.0, 1.0, 1.0, 1.0]
        for r, lo, eff, ramp, start in self.faults:
            if t >= lo:
                if ramp > 0.0 and t < start + ramp:
                    f = 1.0 + (eff - 1.0) * max(t - start, 0.0) / ramp
                else:
                    f = eff
                eta[r] *= f
        return eta
