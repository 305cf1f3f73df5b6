"""Flight metrics, defined once: used by tests, `quadfmu reproduce` and sweeps.

All take numpy arrays sampled at the instants ``t`` (not necessarily uniform).
Positions are the TRUE positions (the plant's outputs), not the measured ones.
"""
from __future__ import annotations

import numpy as np


def _trapz(y: np.ndarray, t: np.ndarray) -> float:
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def position_error_norm(r: np.ndarray, r_ref: np.ndarray) -> np.ndarray:
    """||r - r_ref|| per sample (r, r_ref: (n, 3))."""
    return np.linalg.norm(np.asarray(r) - np.asarray(r_ref), axis=1)


def path_following_error_percent(t, r, r_ref) -> float:
    """Average path-following error in percent (the paper does not define its own):

        100 * integral ||r - r_ref|| dt / integral ||r_ref|| dt.
    """
    t = np.asarray(t, float)
    den = _trapz(np.linalg.norm(np.asarray(r_ref), axis=1), t)
    return 100.0 * _trapz(position_error_norm(r, r_ref), t) / den if den > 0 else float("nan")


def path_distance(r, r_ref) -> np.ndarray:
    """Distance of each position to the reference PATH (the polyline through every reference sample,
    whatever its time): unlike ||r - r_ref|| it does not count a lag along the path, and unlike
    :func:`path_following_error_percent` it does not depend on where the inertial origin is."""
    from scipy.spatial import cKDTree

    r, P = np.asarray(r, float), np.asarray(r_ref, float)
    if len(P) < 2:
        return position_error_norm(r, np.broadcast_to(P, r.shape))
    _, i = cKDTree(P).query(r)
    best = np.linalg.norm(r - P[i], axis=1)
    for a, b in ((i - 1, i), (i, i + 1)):   # the two segments at the nearest sample
        ok = (a >= 0) & (b < len(P))
        a, b = np.clip(a, 0, len(P) - 1), np.clip(b, 0, len(P) - 1)
        d = P[b] - P[a]
        dd = np.einsum("ij,ij->i", d, d)
        s = np.clip(np.einsum("ij,ij->i", r - P[a], d) / np.where(dd > 0, dd, 1.0), 0.0, 1.0)
        dist = np.linalg.norm(r - (P[a] + s[:, None] * d), axis=1)
        best = np.where(ok & (dist < best), dist, best)
    return best


def mean_path_distance(t, r, r_ref) -> float:
    """Time mean of :func:`path_distance` (m): the origin-invariant path-following error."""
    t = np.asarray(t, float)
    return _trapz(path_distance(r, r_ref), t) / (t[-1] - t[0])


def rms_error(t, r, r_ref) -> float:
    """Time-weighted RMS of ||r - r_ref|| (m)."""
    t = np.asarray(t, float)
    e = position_error_norm(r, r_ref)
    return float(np.sqrt(_trapz(e * e, t) / (t[-1] - t[0])))


def max_error(r, r_ref) -> float:
    """Largest ||r - r_ref|| (m)."""
    return float(np.max(position_error_norm(r, r_ref)))


def total_variation_rate(t, u) -> np.ndarray:
    """Total variation of each column of u per second: sum |u_{k+1} - u_k| / (t_end - t_0)."""
    t = np.asarray(t, float)
    u = np.asarray(u, float).reshape(len(t), -1)
    return np.sum(np.abs(np.diff(u, axis=0)), axis=0) / (t[-1] - t[0])


def chattering(t, thrusts) -> float:
    """Chattering measure: the total variation of the rotor thrust commands
    T1..T4 per second, averaged over the rotors (N/s).  A smooth command that
    follows a 1 m/s spiral scores a few N/s; a sign-switching law hundreds."""
    return float(np.mean(total_variation_rate(t, thrusts)))


def peak_control_variation(u) -> float:
    """Largest change of any control channel between consecutive samples."""
    u = np.asarray(u, float)
    u = u.reshape(len(u), -1)
    return float(np.max(np.abs(np.diff(u, axis=0)))) if len(u) > 1 else 0.0


def recovery_time(t, error, t_event: float, tol: float = 0.05) -> float:
    """Time from t_event until |error| stays within tol to the end (nan if never)."""
    t = np.asarray(t, float)
    bad = (t >= t_event) & (np.abs(np.asarray(error, float)) > tol)
    if not np.any(t >= t_event):
        return float("nan")
    if not np.any(bad):
        return 0.0
    last_bad = np.nonzero(bad)[0][-1]
    if last_bad + 1 >= len(t):
        return float("nan")
    return float(t[last_bad + 1] - t_event)
