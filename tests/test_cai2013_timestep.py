"""cai2013-csr's time step: twice the step (safety 0.8 instead of 0.4 of ``min sqrt(m / K)``) gives
the same peak with half the steps (issue 16, equivalence of a candidate speed-up).

Why it can: ``K`` is the sum of a body's contact stiffnesses, so ``sqrt(m / K)`` is already below
the stability limit of the explicit scheme (Gershgorin: with this case's contacts, ``ks = kn / 11``,
the largest eigenvalue of ``M^-1 K`` is at most ``2 K_i / m_i``, the rotations' rows below that, so the
critical step is at least ``sqrt(2) sqrt(m / K)``; ``runtime/timestep.py``); the platens move at
a prescribed strain rate in DEM time, the law passes follow DEM time (``k dt <= visc_eps tau_min``)
and the local damping does not depend on the step. What the step does change is where in time the
contacts are sampled: a bond can break a record earlier or later. The tolerance is that of the pass
interval test (``tests/test_cai2013_pass_interval.py``): 1 % of the peak.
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
PEAK_TOL = 0.01  # |peak (0.8) - peak (0.4)| / peak (0.4)


@pytest.fixture(scope="module")
def two_steps(tmp_path_factory):
    case = tiny_case()
    root = tmp_path_factory.mktemp("cai-timestep")
    spec = specimen_step(root / "specimen", specimen_inputs(case, 3), progress=False)
    runs = {}
    for rate in RATES:
        for safety in SAFETIES:
            test = CsrTest(**dict(case.test, timestep_safety=safety))
            params = csr_params(case, test, rate, "normal", spec / "bodies.npz")
            name = f"rate-{rate:g}-safety-{safety:g}"
            step = yade_step(root, name, "uniaxial_csr", params, seed=3, timeout_s=600, progress=False)
            runs[rate, safety] = read_csr(step.run_dir)
    return runs


@pytest.mark.parametrize("rate", RATES)
def test_twice_the_time_step_keeps_the_peak_with_half_the_steps(two_steps, rate):
    small, large = two_steps[rate, SAFETIES[0]], two_steps[rate, SAFETIES[1]]
    dt_small, dt_large = small["summary"]["dt_s"], large["summary"]["dt_s"]
    assert dt_large == pytest.approx(2 * dt_small, rel=1e-9)
    assert large["summary"]["n_steps"] <= 0.51 * small["summary"]["n_steps"]
    peak = float(np.max(np.asarray(small["records"]["axial_stress_pa"], float)))
    assert peak > 0
    peak_large = float(np.max(np.asarray(large["records"]["axial_stress_pa"], float)))
    assert abs(peak_large - peak) <= PEAK_TOL * peak, (peak_large, peak)
