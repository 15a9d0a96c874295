"""The law extension's log of bond failures: one row per failure, and the counts by mode."""

# Engine side: standard library and numpy only.

from __future__ import annotations

from pavedem.yade_scripts.runtime.laws import kernels as kn_

__all__ = ["BREAK_COLUMNS", "KIND_CODE", "break_row", "breakage_counts"]

# mode: kernels.FAILED_TENSION (2) or FAILED_SHEAR (3); model: KIND_CODE; x, y, z: the contact's midpoint (m)
BREAK_COLUMNS = ["time_s", "iter", "id1", "id2", "mode", "model", "x_m", "y_m", "z_m"]
KIND_CODE = {"linear": 0, "pbond": 1, "burgers": 2}


def break_row(time_s: float, step: int, id1: int, id2: int, mode: int, kind: str, pos1, pos2, wall1, wall2) -> list:
    """One failure's row of :data:`BREAK_COLUMNS`; a wall's own position is not the contact's, so a
    ball-wall contact is placed at the ball."""
    if wall1:
        pos1 = pos2
    if wall2:
        pos2 = pos1
    mid = [0.5 * (pos1[j] + pos2[j]) for j in range(3)]
    return [float(time_s), int(step), int(id1), int(id2), int(mode), KIND_CODE[kind], *mid]


def breakage_counts(breaks, n_bonds_initial: int) -> dict:
    """Numbers of bond failures by mode, and as percentages of the initial bonds."""
    modes = [int(b[4]) for b in breaks]
    n_t = modes.count(kn_.FAILED_TENSION)
    n_s = modes.count(kn_.FAILED_SHEAR)
    base = max(n_bonds_initial, 1)
    return {
        "bonds_initial": n_bonds_initial,
        "normal": n_t,
        "shear": n_s,
        "total": n_t + n_s,
        "normal_pct": 100.0 * n_t / base,
        "shear_pct": 100.0 * n_s / base,
        "total_pct": 100.0 * (n_t + n_s) / base,
    }
