"""The bond-failure log: where a failure is placed and how failures are counted."""

from pavedem.yade_scripts.runtime.laws import kernels as kn_
from pavedem.yade_scripts.runtime.laws.breakage import BREAK_COLUMNS, break_row, breakage_counts


def test_a_failure_is_placed_at_the_contact_midpoint_and_a_wall_contact_at_its_ball():
    row = dict(
        zip(
            BREAK_COLUMNS, break_row(0.5, 10, 3, 7, kn_.FAILED_SHEAR, "pbond", (0, 0, 0), (2e-3, 0, 4e-3), False, False)
        )
    )
    assert (row["x_m"], row["y_m"], row["z_m"]) == (1e-3, 0.0, 2e-3)
    assert (row["id1"], row["id2"], row["mode"], row["model"], row["iter"]) == (3, 7, kn_.FAILED_SHEAR, 1, 10)
    # a wall's position is its own origin, far from the contact: the ball's is used
    for wall1, wall2, ball in ((True, False, (5, 6, 7)), (False, True, (1, 2, 3))):
        r = break_row(0.0, 0, 0, 1, kn_.FAILED_TENSION, "linear", (1, 2, 3), (5, 6, 7), wall1, wall2)
        assert r[-3:] == [float(v) for v in ball]


def test_counts_by_mode_against_the_initial_bonds():
    rows = [[0, 0, 0, 1, kn_.FAILED_TENSION, 1, 0, 0, 0]] * 3 + [[0, 0, 0, 1, kn_.FAILED_SHEAR, 1, 0, 0, 0]]
    c = breakage_counts(rows, 200)
    assert (c["normal"], c["shear"], c["total"]) == (3, 1, 4)
    assert (c["normal_pct"], c["shear_pct"], c["total_pct"]) == (1.5, 0.5, 2.0)
    assert breakage_counts([], 0)["total_pct"] == 0.0  # no bonds: no division by zero
