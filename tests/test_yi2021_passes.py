"""The yi2021 contact-law pass interval against a Burgers element's closed form (|K*| under a sine).

The pass updates the viscous displacements once per interval h (the force held over it): first-order
in h / tau_fast. A mastic fitted to the lab |E*| (docs/results/yi2021-fitted-burgers.csv) relaxes in
12.5 ms; at 1 Hz and the former 20 passes a cycle (h / tau = 4) the element carried far less than its
closed form. ``passes_per_cycle`` raises the passes until h / tau <= test.viscous_step_max.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pavedem.workflows.yi2021 import DynamicModulusTest
from pavedem.workflows.yi2021_contacts import fastest_burgers_time_s, passes_per_cycle
from pavedem.yade_scripts import run_yade_job
from pavedem.yade_scripts.reader import read_json
from pavedem.yade_scripts.runtime.laws import analytic
from pavedem.yade_scripts.runtime.laws.analytic import fast_time_constant
from pavedem.yade_scripts.verify_laws import BURGERS, DT_S

# the lab-fitted mastic of the ageing state "none" (E1, eta1, E2, eta2: Pa, Pa s), and the paper's Table 3
FITTED = (1.005483e10, 8.2972213e08, 1.7146474e10, 3.6333383e08)
TABLE_3 = (4.6920e7, 2.6190e8, 5.5580e7, 3.8838e8)


def _contacts(macro, t_m=1e-3, time_scale=1.0) -> dict:
    km, cm, kk, ck = (v * t_m for v in macro)
    model = {"kind": "burgers", "km_n_m": km, "cm_ns_m": cm, "kk_n_m": kk, "ck_ns_m": ck}
    return {"time_scale": time_scale, "pairs": {"mortar-mortar": [{"model": model}]}}


def test_passes_follow_the_fastest_relaxation_and_leave_the_papers_set_alone():
    test = DynamicModulusTest()
    tau = fast_time_constant(*FITTED)
    assert fastest_burgers_time_s(_contacts(FITTED)) == pytest.approx(tau)
    assert fastest_burgers_time_s(_contacts(FITTED, time_scale=4.0)) == pytest.approx(tau / 4)  # viscosities / 4
    for f_hz in (25.0, 10.0, 5.0, 1.0):
        n = passes_per_cycle(test, _contacts(FITTED), f_hz)
        h_s = 1.0 / (f_hz * n)  # a pass interval in lab time
        assert n >= test.law_passes_per_cycle and h_s / tau <= test.viscous_step_max
        assert 1.0 / (f_hz * (n - 1)) / tau > test.viscous_step_max or n == test.law_passes_per_cycle  # no more
        # the paper's Table 3 relaxes in seconds: 20 passes a cycle are enough at every frequency
        assert passes_per_cycle(test, _contacts(TABLE_3), f_hz) == test.law_passes_per_cycle
    assert passes_per_cycle(DynamicModulusTest(viscous_step_max=None), _contacts(FITTED), 1.0) == 20
    assert passes_per_cycle(test, {"pairs": {}}, 1.0) == 20  # no Burgers contact


def _sine_amplitude_error(k_steps: int, frequency_hz: float, params: tuple, run_dir) -> float:
    """|F| of YADE's two-sphere sine scene at a fixed pass interval over the closed form |K*| u0, minus 1."""
    km, cm, kk, ck = params
    burgers = dict(BURGERS, km_n_m=km, cm_ns_m=cm, kk_n_m=kk, ck_ns_m=ck)
    duration = 5.0 / frequency_hz
    scene = {"scenario": "sine", "burgers": burgers, "u0_m": 1e-5, "frequency_hz": frequency_hz}
    job = {"scenes": {"sine": dict(scene, duration_s=duration, k=k_steps, dt_s=DT_S, record_every=5)}}
    run_yade_job("laws_pair", job, run_dir, timeout_s=600)
    res = read_json(run_dir, "results.json")["sine"]
    t, f = np.asarray(res["t"], float), np.asarray(res["fn"], float)
    w = 2 * math.pi * frequency_hz
    window = t >= duration - 2.0 / frequency_hz  # the transient (tau_M = 8 ms here) long gone
    basis = np.column_stack([np.sin(w * (t[window] - DT_S)), np.cos(w * (t[window] - DT_S)), np.ones(window.sum())])
    a, b, _ = np.linalg.lstsq(basis, f[window], rcond=None)[0]
    k_abs, _ = analytic.complex_stiffness(w, km, cm, kk, ck)
    return math.hypot(a, b) / (float(k_abs) * 1e-5) - 1.0


def test_the_engines_burgers_element_needs_the_passes_the_rule_gives(tmp_path):
    # the fitted mastic in a time frame 10x faster (its 1 Hz at 10 Hz: the same h / tau at a tenth of the
    # steps), at the verification scenes' contact stiffness and time step
    km = BURGERS["km_n_m"]
    e1, eta1, e2, eta2 = FITTED
    params = (km, km * eta1 / e1 / 10, km * e2 / e1, km * eta2 / e1 / 10)
    f_hz = 10.0
    steps_per_cycle = 1.0 / (f_hz * DT_S)
    contacts = {
        "pairs": {
            "mortar-mortar": [{"model": dict(zip(("km_n_m", "cm_ns_m", "kk_n_m", "ck_ns_m"), params), kind="burgers")}]
        }
    }
    n = passes_per_cycle(DynamicModulusTest(), contacts, f_hz)
    coarse = _sine_amplitude_error(int(steps_per_cycle / 20), f_hz, params, tmp_path / "coarse")
    fine = _sine_amplitude_error(int(steps_per_cycle / n), f_hz, params, tmp_path / "fine")
    # first-order error ~0.065 h / tau for this element: about -26 % at h / tau = 4, about -1 % at 0.15
    assert coarse < -0.15, coarse
    assert abs(fine) < 0.015, (n, fine)


def test_a_run_made_before_the_rule_resumes_with_its_former_passes():
    from pavedem.config import load_case
    from pavedem.workflows.yi2021 import Yi2021DynamicModulus

    case = load_case("yi2021-dynmod", preset="quick")
    today = Yi2021DynamicModulus(case=case, ageing=("none",), frequencies_hz=(1.0,))
    stored = today.inputs()
    assert stored["viscous_step_max"] == DynamicModulusTest().viscous_step_max
    assert Yi2021DynamicModulus.from_inputs(case, stored).validate().viscous_step_max == stored["viscous_step_max"]
    # inputs.json of 2026-12-23 had no such key: its steps' parameters (20 passes a cycle) must not change
    older = {k: v for k, v in stored.items() if k != "viscous_step_max"}
    assert Yi2021DynamicModulus.from_inputs(case, older).validate().viscous_step_max is None
