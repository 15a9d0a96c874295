"""cai2013-csr's time step: twice the step (safety 0.8 instead of 0.4 of ``min sqrt(m / K)``) gives
the same peak with half the steps (issue 16, equivalence of a candidate speed-up).

Why it can: ``K`` is the sum of a body's contact stiffnesses, so ``sqrt(m / K)`` is already below
the stability limit of the explicit scheme (Gershgorin: with this case's contacts, ``ks = kn / 11``,
the largest eigenvalue of ``M^-1 K`` is at most ``2 K_i / m_i``, the rotations' rows below that, so the
critical step is at least ``sqrt(2) sqrt(m / K)``; ``runtime/timestep.py``); the platens move at
a prescribed strain rate in DEM time, the law passes follow DEM time (``k dt <= visc_eps tau_min``)
and the local damping does not depend on the step. What the step does change is where in time the
contacts are sampled: a bond can break a record earlier or later. On the tiny specimen that sampling
scatters the brittle peak by about 1 %, so the doubled step is held to that scatter (below); the
quick and paper presets' comparisons are in the case file and docs/verification.md.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_cai2013 import tiny_case

from pavedem.workflows.cai2013 import CsrTest, csr_params, read_csr
from pavedem.workflows.specimen import specimen_inputs, specimen_step
from pavedem.workflows.steps import yade_step

pytestmark = [pytest.mark.engine, pytest.mark.usefixtures("yade_available")]

RATES = (0.005, 5e-5)  # the paper's fastest (most brittle) and slowest (most viscous flow) rates
SAFETIES = (0.4, 0.8)
# The tiny specimen's brittle peak is chaotic: a step a few per cent shorter or longer, which changes no
# physics, moves it by up to 1 % (0.005 1/s: 2.893-2.938 MPa over safety 0.38-0.42 on an AVX-512
# machine, 2026-12-24), and where one run lands depends on the CPU's rounding. So the peak at twice the
# step must lie within the 95 % prediction interval of five such null runs (mean +- t s sqrt(1 + 1/n)):
# it shows no change beyond the specimen's own scatter, which is all a tiny specimen can show (there:
# 2.950 MPa, +1.2 % of the nulls' mean, interval +-2.0 %; at 0.00005 1/s -0.5 %, interval +-0.7 %).
NULL_SAFETIES = (0.38, 0.39, 0.4, 0.41, 0.42)


@pytest.fixture(scope="module")
def two_steps(tmp_path_factory):
    case = tiny_case()
    root = tmp_path_factory.mktemp("cai-timestep")
    spec = specimen_step(root / "specimen", specimen_inputs(case, 3), progress=False)
    runs = {}
    for rate in RATES:
        for safety in sorted({*SAFETIES, *NULL_SAFETIES}):
            test = CsrTest(**dict(case.test, timestep_safety=safety))
            params = csr_params(case, test, rate, "normal", spec / "bodies.npz")
            name = f"rate-{rate:g}-safety-{safety:g}"
            step = yade_step(root, name, "uniaxial_csr", params, seed=3, timeout_s=600, progress=False)
            runs[rate, safety] = read_csr(step.run_dir)
    return runs


def _peak_pa(run) -> float:
    return float(np.max(np.asarray(run["records"]["axial_stress_pa"], float)))


@pytest.mark.parametrize("rate", RATES)
def test_twice_the_time_step_keeps_the_peak_with_half_the_steps(two_steps, rate):
    small, large = two_steps[rate, SAFETIES[0]], two_steps[rate, SAFETIES[1]]
    dt_small, dt_large = small["summary"]["dt_s"], large["summary"]["dt_s"]
    assert dt_large == pytest.approx(2 * dt_small, rel=1e-9)
    assert large["summary"]["n_steps"] <= 0.51 * small["summary"]["n_steps"]
    from scipy.stats import t

    nulls = np.array([_peak_pa(two_steps[rate, s]) for s in NULL_SAFETIES])
    assert nulls.min() > 0
    n = len(nulls)
    half = t.ppf(0.975, n - 1) * nulls.std(ddof=1) * np.sqrt(1 + 1 / n)
    assert half <= 0.03 * nulls.mean()  # the nulls themselves agree: the specimen is not wildly chaotic
    assert abs(_peak_pa(large) - nulls.mean()) <= half, (_peak_pa(large), nulls)
