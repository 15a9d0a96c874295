"""cai2013-csr's time step: twice the step (safety 0.8 instead of 0.4 of ``min sqrt(m / K)``) gives
the same peak with half the steps (issue 16, equivalence of a candidate speed-up).

Why it can: ``K`` is the sum of a body's contact stiffnesses, so ``sqrt(m / K)`` is already below
the stability limit of the explicit scheme (Gershgorin: with this case's contacts, ``ks = kn / 11``,
the largest eigenvalue of ``M^-1 K`` is at most ``2 K_i / m_i``, the rotations' rows below that, so the
critical step is at least ``sqrt(2) sqrt(m / K)``; ``runtime/timestep.py``); the platens move at
a prescribed strain rate in DEM time, the law passes follow DEM time (``k dt <= visc_eps tau_min``)
and the local damping does not depend on the step. What the step does change is where in time the
contacts are sampled: a bond can break a record earlier or later. The tolerance is 2 % of the peak
beyond the band that steps 5 % shorter or longer give (the tiny specimen's own scatter, below).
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
# The tiny specimen's brittle peak is chaotic: a step 5 % shorter or longer, which changes no physics,
# moves it by up to 1 % (0.005 1/s: 2.893 / 2.899 / 2.918 MPa at safety 0.38 / 0.40 / 0.42, and 2.938 /
# 2.927 at 0.39 / 0.41, on an AVX-512 machine, 2026-12-24), and where one run lands in that band
# depends on the CPU's rounding. So twice the step is compared with the mean of three such null
# changes, beyond their own half-range. Twice the step there: 2.950 MPa, +1.6 % of that mean (+0.56 %
# against the single 0.4 run on the machines of 2026-12-22); at 0.00005 1/s -0.5 %. The paper preset's
# doubled step is thus stated to keep the peak within 2 % (the pass interval test's 1 % is for the
# viscous step, where the peak moves far less).
NULL_SAFETIES = (0.38, 0.4, 0.42)
PEAK_TOL = 0.02  # of the null runs' mean peak, beyond their half-range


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
    band = np.array([_peak_pa(two_steps[rate, s]) for s in NULL_SAFETIES])
    assert band.min() > 0
    assert np.ptp(band) <= 0.02 * band.mean()  # the null changes agree to +-1 % among themselves
    peak_large = _peak_pa(large)
    assert abs(peak_large - band.mean()) <= PEAK_TOL * band.mean() + np.ptp(band) / 2, (peak_large, band)
