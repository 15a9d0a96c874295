"""cai2013-csr without the engine: bad input refused (exit 2, field named, nothing written), the analysis helpers."""

from __future__ import annotations

import numpy as np
import pytest

from pavedem.analysis.compression import dilation_of, inertia_bound, peak_of, power_law_fit
from pavedem.cli import main
from pavedem.config import load_case
from pavedem.report.cai2013 import strain_levels
from pavedem.workflows.cai2013 import csr_params, csr_test, time_factor
from pavedem.yade_scripts.runtime.compression.lateral import lateral_extent_m


@pytest.mark.parametrize(
    "args, field",
    [
        (["--rates", "0,0.0005"], "--rates"),
        (["--rates", "-0.005"], "--rates"),
        (["--rates", "0.005,0.005"], "--rates"),  # the same rate twice would run twice into one step directory
        (["--rates", "inf"], "--rates"),
        (["--final-strain", "0"], "--final-strain"),
        (["--final-strain", "0.6"], "--final-strain"),
        (["--strength", "lognormal"], "--strength"),
        (["--set", "test.strength=lognormal"], "test.strength"),
        (["--set", "test.final_strain=0.51"], "test.final_strain"),
        (["--set", "test.rates_1_s=[0.005, -1.0]"], "test.rates_1_s"),
        (["--workers", "0"], "--workers"),
        (["--timeout-h", "-1"], "--timeout-h"),
        (["--burgers", "mine.csv"], "--burgers"),  # a yi2021-dynmod option
    ],
)
def test_bad_input_exits_2_naming_the_field_and_writes_nothing(args, field, tmp_path, capsys):
    root = tmp_path / "runs"
    try:
        code = main(["reproduce", "cai2013-csr", "--root", str(root), *args])
    except SystemExit as exc:  # argparse refuses an unknown choice itself (exit 2)
        code = exc.code
    assert code == 2
    assert field in capsys.readouterr().err
    assert not root.exists()


def test_time_scaling_factors_of_the_case_file():
    """Paper: 0.005 1/s at 100 x the speed; the lower rates at that speed with viscosities / 1,000 and / 10,000."""
    case = load_case("cai2013-csr")
    test = csr_test(case)
    assert [time_factor(test, r) for r in (0.005, 0.0005, 0.00005)] == pytest.approx([100, 1000, 10000])
    for rate in test.rates_1_s:
        p = csr_params(case, test, rate, "weibull", "bodies.npz")
        assert p["dem_strain_rate_1_s"] == pytest.approx(0.5)  # one platen speed for every rate
        assert p["contacts"]["time_scale"] == pytest.approx(0.5 / rate)
        assert p["contacts"]["strength_rate"]["rate_1_s"] == rate
        model = p["contacts"]["pairs"]["aggregate-aggregate"][0]["model"]
        assert model["normal_strength_n"]["kind"] == "weibull" and model["normal_strength_n"]["shape"] == 1.1
    speed = csr_test(case.model_copy(update={"test": dict(case.test, time_scaling="speed")}))
    assert csr_params(case, speed, 0.00005, "normal", "b.npz")["dem_strain_rate_1_s"] == pytest.approx(0.005)


def test_lateral_extent_of_a_ring_and_its_expansion():
    """Particles of radius r centred on a circle of radius R: the extent is R + r; scaled rings scale it."""
    rng = np.random.default_rng(0)
    angles = rng.uniform(0, 2 * np.pi, 400)
    z = rng.uniform(0.0, 0.1, 400)
    big_r, r = 0.02, 0.002
    pos = np.column_stack([big_r * np.cos(angles), big_r * np.sin(angles), z])
    pos = np.vstack([pos, [[0.0, 0.0, 0.05]]])  # an interior particle does not count
    rad = np.full(len(pos), r)
    extent, n = lateral_extent_m(pos, rad, 0.04, 0.06, n_sectors=12)
    assert n == np.sum((pos[:, 2] >= 0.04) & (pos[:, 2] <= 0.06))
    assert extent == pytest.approx(big_r + r, rel=2e-2)  # the band's centroid is within a few % of the axis
    moved = pos.copy()
    moved[:, :2] *= 1.01
    extent2, _ = lateral_extent_m(moved, rad, 0.04, 0.06, n_sectors=12)
    assert extent2 - extent == pytest.approx(0.01 * big_r, rel=0.05)


def test_power_law_fit_recovers_exponent_and_sigma0():
    rates = np.array([0.005, 0.0005, 0.00005])
    peaks = 3.19e6 * (rates / 0.0005) ** 0.325
    fit = power_law_fit(rates, peaks, 0.0005)
    assert fit["exponent"] == pytest.approx(0.325) and fit["sigma0_pa"] == pytest.approx(3.19e6)
    assert fit["r2"] == pytest.approx(1.0)


def test_peak_and_dilation_of_synthetic_curves():
    eps = np.linspace(0, 0.05, 101)
    stress = np.exp(-(((eps - 0.01) / 0.01) ** 2))
    assert peak_of(eps, stress) == {"peak_stress_pa": 1.0, "strain_at_peak": pytest.approx(0.01), "peaked": True}
    assert peak_of(eps, eps)["peaked"] is False
    radial = -np.where(eps < 0.01, 0.2 * eps, 0.002 + 1.0 * (eps - 0.01))  # Poisson 0.2, then dilating
    d = dilation_of(eps, eps + 2 * radial)
    assert d["dilation_onset_strain"] == pytest.approx(0.01)
    # eps_v = 0 where |eps_r| = eps_a / 2: 0.002 + (e - 0.01) = e / 2 -> e = 0.016
    assert d["volume_recovered_strain"] == pytest.approx(0.016, abs=1e-3)


def test_inertia_bound_of_a_linear_ramp():
    """E = 1 GPa, rho = 1000 kg/m3: c = 1000 m/s; closing at 0.01 m/s the bound is rho c v / 2 = 5 kPa."""
    eps = np.linspace(0, 0.01, 51)
    bound = inertia_bound(eps, 1e9 * eps, 0.01, 1000.0)
    assert bound["wave_speed_m_s"] == pytest.approx(1000.0)
    assert bound["inertia_bound_pa"] == pytest.approx(5000.0)
    assert bound["inertia_bound_ratio"] == pytest.approx(5000.0 / 1e7)


def test_lateral_extent_leaves_out_particles_that_touch_nothing():
    """Unbonded floaters drift off the free surface at constant speed; they must not read as bulging."""
    rng = np.random.default_rng(1)
    angles = rng.uniform(0, 2 * np.pi, 400)
    big_r, r = 0.02, 0.002
    ring = np.column_stack([big_r * np.cos(angles), big_r * np.sin(angles), rng.uniform(0.04, 0.06, 400)])
    # one drifting particle in every sector, 10 mm outside the ring
    phi = (np.arange(12) + 0.5) * 2 * np.pi / 12
    free = np.column_stack([(big_r + 0.01) * np.cos(phi), (big_r + 0.01) * np.sin(phi), np.full(12, 0.05)])
    pos = np.vstack([ring, free])
    rad = np.full(len(pos), r)
    attached = np.r_[np.ones(len(ring), bool), np.zeros(len(free), bool)]
    alone, n_alone = lateral_extent_m(ring, rad[: len(ring)], 0.04, 0.06)
    with_free, n = lateral_extent_m(pos, rad, 0.04, 0.06, attached=attached)
    assert with_free == alone and n == n_alone == len(ring)
    counted, _ = lateral_extent_m(pos, rad, 0.04, 0.06)  # counting them: the ring seems 10 mm wider
    assert counted == pytest.approx(big_r + 0.01 + r, rel=1e-2)


def test_front_view_strain_levels_follow_the_final_strain():
    assert strain_levels(0.05) == (0.005, 0.01, 0.02, 0.05)
    assert strain_levels(0.1) == (0.005, 0.01, 0.02, 0.05, 0.1)
    assert strain_levels(0.01) == (0.005, 0.01)
    assert strain_levels(0.003) == (0.003,)
