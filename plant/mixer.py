"""The mixer (6): rotor thrusts <-> thrust and moments.

Rotor layout and spin directions (the project's convention, read off (6)):
rotor 1 on +x, rotor 2 on +y, rotor 3 on -x, rotor 4 on -y (body frame, x
forward, y right, z down), arm length l from A.  Signed spin rates
s = (+1, -1, +1, -1) about body z, so that the sum of signed spin rates is the
paper's Omega_bar_P = Omega_1 - Omega_2 + Omega_3 - Omega_4, and the reaction
(drag) torque of rotor i on the body is -s_i c_T T_i about z.

    u1 = T1 + T2 + T3 + T4               (total thrust, acting along body -z)
    u2 = l (T4 - T2)                      (roll moment about body x)
    u3 = l (T1 - T3)                      (pitch moment about body y)
    u4 = c_T (-T1 + T2 - T3 + T4)         (yaw moment about body z)

Plant and controllers both use these functions: the plant with the true
geometry, each controller with its own belief of l and c_T.
"""
from __future__ import annotations

import numpy as np

SPIN_SIGNS = (1.0, -1.0, 1.0, -1.0)


def mixer_matrix(arm_length: float, c_T: float) -> np.ndarray:
    """The 4x4 matrix of (6) mapping (T1..T4) to (u1..u4)."""
    l = arm_length
    return np.array(
        [
            [1.0, 1.0, 1.0, 1.0],
            [0.0, -l, 0.0, l],
            [l, 0.0, -l, 0.0],
            [-c_T, c_T, -c_T, c_T],
        ]
    )


def wrench_from_thrusts(T1: float, T2: float, T3: float, T4: float,
                        arm_length: float, c_T: float) -> tuple[float, float, float, float]:
    """(6) in plain floats (used in the plant's per-step path)."""
    return (
        T1 + T2 + T3 + T4,
        arm_length * (T4 - T2),
        arm_length * (T1 - T3),
        c_T * (-T1 + T2 - T3 + T4),
    )


def thrusts_from_wrench(u1: float, u2: float, u3: float, u4: float,
                        arm_length: float, c_T: float) -> tuple[float, float, float, float]:
    """Inverse of (6) in closed form; bijective iff l c_T != 0.

    T1 = u1/4 + u3/(2l) - u4/(4c_T),  T2 = u1/4 - u2/(2l) + u4/(4c_T),
    T3 = u1/4 - u3/(2l) - u4/(4c_T),  T4 = u1/4 + u2/(2l) + u4/(4c_T).
    """
    if arm_length * c_T == 0.0:
        raise ValueError("mixer (6) is singular: arm_length * c_T must be nonzero")
    a = 0.25 * u1
    b = u2 / (2.0 * arm_length)
    c = u3 / (2.0 * arm_length)
    d = u4 / (4.0 * c_T)
    return (a + c - d, a - b + d, a - c - d, a + b + d)
