"""Four-point bending of a parallel-bonded cubic lattice through the contact-law extension (issue 13).

The PFC linear parallel bond on a stress-free, just-touching simple cubic lattice makes a beam
whose tension and compression moduli differ (the linear part carries no tension) and whose shear
is carried by the bond alone when the linear part slides (friction 0 here, so that it always
does). The load against roller travel is checked against Timoshenko beam theory for such a
two-modulus section, written from PFC's definitions, not from the job's output.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_four_point_bending import bent_lattice_beam

from pavedem.config.contacts import ContactsConfig

_trapezoid = getattr(np, "trapezoid", None) or np.trapz  # numpy >= 2 / 1.x

pytestmark = [pytest.mark.engine, pytest.mark.usefixtures("yade_available")]

R = 0.005  # ball radius (m); lattice spacing d = 2R
L_BEAM, W, H = 0.40, 0.03, 0.05  # 40 x 3 x 5 balls
SUPPORT_SPAN, LOADING_SPAN = 0.33, 0.11  # rollers over lattice sites: shear span a = 0.11 m = 2.2 H
EMOD, BOND_EMOD, BOND_KRATIO = 4.8e8, 1.2e8, 3.0  # Table 7's mortar-mortar moduli (Pa)


def _contacts(friction: float) -> dict:
    """Mortar-mortar parallel bonds that cannot break, frictionless rollers."""
    return ContactsConfig.model_validate(
        {
            "pairs": {
                "mortar-mortar": [
                    {
                        "kind": "pbond",
                        "emod_pa": EMOD,
                        "kratio": 3.0,
                        "friction": friction,
                        "bond_emod_pa": BOND_EMOD,
                        "bond_kratio": BOND_KRATIO,
                        "tensile_pa": 1e13,
                        "cohesion_pa": 1e13,
                    }
                ],
                "mortar-wall": [{"kind": "linear", "kn_n_m": 1e8, "ks_n_m": 1e8, "friction": 0.0}],
            }
        }
    ).to_job()


def timoshenko_load_per_travel_n_m(
    r_m, n_cols, n_layers, emod_pa, bond_emod_pa, bond_kratio, support_span_m, a_m, linear_tension=False, shear=True
):
    """Total roller load per loading-roller travel, P / delta (N/m), for the two-modulus lattice beam.

    PFC definitions (ball-ball, L = 2r, A = pi r^2, I = pi r^4 / 4): linear kn = A E*/L, bond
    kb = A Ebar*/L, bond shear ksb = kb / kratio_b, bond rolling kr = (Ebar*/L) I. An x-bond in
    compression carries kn + kb, in tension kb alone. Plane sections over the layers at z_i:
    neutral axis z0 from sum_i k_i (z_i - z0) = 0 and
        EI = d n_cols sum_i k_i (z_i - z0)^2 + n_cols n_layers kr d                  (N m^2).
    Shear by the bond alone: G = ksb / (2 d) (no ball rotation relative to the material), and the
    shear coefficient kappa of the two-modulus rectangle from Jourawski's stress with the
    transformed section, 1 / (kappa A) = int (Q*(z) / (I* b))^2 b dz. Two loads F = P/2 at a from
    each support of span L_s; deflection under a load (Timoshenko):
        delta = F a^2 (3 L_s - 4 a) / (6 EI) + F a / (kappa G A).
    ``linear_tension`` (the linear part pulling too: one modulus) and ``shear=False`` (Euler-
    Bernoulli) are the readings the test must tell apart.
    """
    d = 2 * r_m
    kn = math.pi * r_m**2 * emod_pa / d
    kb = math.pi * r_m**2 * bond_emod_pa / d
    ksb = kb / bond_kratio
    kr = bond_emod_pa / d * math.pi * r_m**4 / 4
    z = r_m + d * np.arange(n_layers)
    z0 = z.mean()
    for _ in range(50):  # sagging: compression above z0
        k = np.where((z > z0) | linear_tension, kn + kb, kb)
        z0 = float(np.sum(k * z) / np.sum(k))
    ei = d * n_cols * np.sum(k * (z - z0) ** 2) + n_cols * n_layers * kr * d
    # continuum two-modulus rectangle of the same depth for the shear coefficient
    h, b = n_layers * d, n_cols * d
    zc = np.linspace(0.0, h, 4001)
    e_c, e_t = (kn + kb) / d, (kn + kb if linear_tension else kb) / d  # moduli of the lattice (N/m^2)
    zn = h * math.sqrt(e_c) / (math.sqrt(e_c) + math.sqrt(e_t))  # force balance: e_t zn^2 = e_c (h - zn)^2
    e = np.where(zc > zn, e_c, e_t)
    first = np.array([_trapezoid(e[zc >= s] * (zc[zc >= s] - zn), zc[zc >= s]) * b for s in zc])
    inertia = _trapezoid(e * (zc - zn) ** 2, zc) * b
    shear_area = 1.0 / _trapezoid((first / (inertia * b)) ** 2 * b, zc)  # kappa A
    g = ksb / (2 * d)
    per_f = a_m**2 * (3 * support_span_m - 4 * a_m) / (6 * ei) + (a_m / (shear_area * g) if shear else 0.0)
    return 2.0 / per_f, {"ei_n_m2": float(ei), "kappa": float(shear_area / (b * h)), "neutral_axis_m": z0}


@pytest.fixture(scope="module")
def pb_beam(tmp_path_factory):
    # mortar balls (phase 2) with parallel bonds through the law extension, stages of 0.1 mm
    tmp = tmp_path_factory.mktemp("pbbeam")
    beam, spans = (L_BEAM, W, H), (SUPPORT_SPAN, LOADING_SPAN)
    job = {"contacts": _contacts(friction=0.0), "law_pass_interval": 10}
    n, summary, _ = bent_lattice_beam(tmp, R, beam, spans, core_z_m=R, stage_travel_m=1e-4, phase=2, **job)
    return n, summary


def test_parallel_bond_beam_load_matches_two_modulus_timoshenko(pb_beam):
    (_, n_cols, n_layers), summary = pb_beam
    a = (SUPPORT_SPAN - LOADING_SPAN) / 2
    args = (R, n_cols, n_layers, EMOD, BOND_EMOD, BOND_KRATIO, SUPPORT_SPAN, a)
    slope, parts = timoshenko_load_per_travel_n_m(*args)
    assert parts["kappa"] == pytest.approx(5 / 6, rel=1e-3)  # the rectangle's, whatever the two moduli
    # the other readings are far off, so the check below can tell them apart: no shear deflection
    # gives +27 %, a linear part that pulls (one modulus) about twice the load
    assert timoshenko_load_per_travel_n_m(*args, shear=False)[0] > 1.2 * slope
    assert timoshenko_load_per_travel_n_m(*args, linear_tension=True)[0] > 1.5 * slope
    assert len(summary["stages"]) == 2
    for stage in summary["stages"]:
        assert stage["quasi_static"], stage
        # measured +3 %: the rolling springs of the vertical bonds, which resist the shear warping of
        # the section, are left out of the closed form (kr / (ksb d^2) is about 0.19 here)
        assert stage["load_n"] / stage["roller_travel_m"] == pytest.approx(slope, rel=0.06), parts
