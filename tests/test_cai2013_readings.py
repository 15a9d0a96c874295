"""The readings of Cai et al. (2013) the built-in case rests on: bond strengths at the tuning rate, moments with the bond."""

from __future__ import annotations

import numpy as np
import pytest

from pavedem.config import load_case
from pavedem.workflows.cai2013 import csr_params, csr_test
from pavedem.yade_scripts import run_yade_job
from pavedem.yade_scripts import verify_laws as V
from pavedem.yade_scripts.reader import read_json
from pavedem.yade_scripts.runtime.laws.assign import LawTable
from pavedem.yade_scripts.runtime.laws.burgers_group import BurgersGroup
from pavedem.yade_scripts.runtime.laws.models import model_from_dict

PRESETS = ("quick", "medium", "paper")
TUNED_RATE_1_S = 0.005  # the paper: parameters "chosen by trial and error ... at a constant strain rate of 0.005 s-1"


def _burgers_entry(case):
    (entry,) = case.contacts.pairs["aggregate-aggregate"]
    return entry


@pytest.mark.parametrize("preset", PRESETS)
def test_bond_strengths_hold_at_the_tuning_rate_and_scale_by_the_exponent(preset):
    """At 0.005 1/s the drawn strengths are the case's own; at r they are ((r / 0.005)^n) times them."""
    case = load_case("cai2013-csr", preset=preset)
    test = csr_test(case)
    sr = case.contacts.strength_rate
    assert sr.rate0_1_s == TUNED_RATE_1_S
    strength = _burgers_entry(case).normal_strength_n
    assert strength.kind == "normal" and strength.mean > 0
    for rate in test.rates_1_s:
        table = LawTable.from_params(csr_params(case, test, rate, "normal", "bodies.npz")["contacts"])
        expected = (rate / TUNED_RATE_1_S) ** sr.exponent
        if rate == TUNED_RATE_1_S:
            assert table.strength_factor == 1.0  # exactly the case's strengths
        assert table.strength_factor == pytest.approx(expected, rel=1e-12)
        # the drawn strengths: the case's distribution times the factor (same seed, same draw)
        model_idx = np.zeros(2000, dtype=np.int64)
        drawn = table.draw_strengths(model_idx, np.random.default_rng(7))["normal_n"]
        raw = np.maximum(np.random.default_rng(7).normal(strength.mean, strength.sd, 2000), 0.0)
        np.testing.assert_allclose(drawn, raw * expected, rtol=1e-12)
    # the lower rates: a tenth of the rate, (0.1)^n of the strength
    lower = LawTable.from_params(csr_params(case, test, TUNED_RATE_1_S / 10, "normal", "b.npz")["contacts"])
    assert lower.strength_factor == pytest.approx(0.1**sr.exponent, rel=1e-12)


@pytest.mark.parametrize("preset", PRESETS)
def test_moments_go_with_the_bond_in_the_built_in_case(preset):
    entry = _burgers_entry(load_case("cai2013-csr", preset=preset))
    assert entry.moments and not entry.moments_without_bond


def test_moment_mask_of_bonded_never_bonded_and_new_contacts():
    """Moments only where a contact bond is drawn, unless moments_without_bond; new contacts have none."""
    spec = dict(V.BURGERS, normal_strength_n=1.0)
    r = np.full(3, 0.01)
    strengths = {"normal_n": np.array([0.0, 2.0, 0.0]), "shear_n": np.array([0.0, 2.0, 0.0])}
    for keep, expected in ((False, [0.0, 1.0, 0.0]), (True, [1.0, 1.0, 1.0])):
        model = model_from_dict(dict(spec, moments_without_bond=keep))
        vals = BurgersGroup.values(model, r, r, False, strengths, np.zeros(3))
        assert vals["moments"].tolist() == expected
        table = LawTable.from_params(
            {"pairs": {"mortar-mortar": [{"model": dict(spec, moments_without_bond=keep), "ratio": 1.0}]}}
        )
        new = table.models[table.unbonded_index["mortar-mortar"]]
        zero = {"normal_n": np.zeros(1), "shear_n": np.zeros(1)}
        assert BurgersGroup.values(new, r[:1], r[:1], False, zero, np.zeros(1))["moments"].tolist() == [float(keep)]
    model = model_from_dict(dict(spec, moments=False))
    assert not BurgersGroup.values(model, r, r, False, strengths, np.zeros(3))["moments"].any()


# -- in YADE: two spheres, rotated about x (bending) and z (twisting) the whole time -------------
DT_S = V.DT_S
W = 1.0  # relative rotation rate (rad/s), bending and twisting
K = 10  # law pass every 10 steps
BONDED = dict(V.BURGERS_BONDED)  # Burgers with moments; contact bond 2 N normal, 1 N shear


def _scenes(keep: bool) -> dict:
    model = dict(BONDED, moments_without_bond=keep)
    # compress by 1e-5 m (Fn ~ 1 N), shear at 5 mm/s (the 1 N bond breaks after ~2e-5 m), hold
    shear = [[1000, 0.0, -1e-3, W, W], [2000, 5e-3, 0.0, W, W], [1000, 0.0, 0.0, W, W]]
    # spheres 0.1 mm apart: approach to a 1e-5 m overlap (a contact formed in the run), then rotate
    new = [[2000, 0.0, -(1e-4 + 1e-5) / (2000 * DT_S)], [2000, 0.0, 0.0, W, W]]
    common = {"scenario": "path", "model_key": "burgers", "burgers": model, "k": K, "dt_s": DT_S, "record_every": 1}
    return {
        "shear_break": dict(common, segments=shear),
        "never_bonded": dict(
            common,
            segments=shear[:1] + [[1000, 0.0, 0.0, W, W]],
            burgers=dict(model, normal_strength_n=0.0, shear_strength_n=None),
        ),
        "new_contact": dict(common, segments=new, gap_m=1e-4, bond_now=False),
    }


@pytest.fixture(scope="module")
def moment_runs(tmp_path_factory):
    out = {}
    for keep in (False, True):
        run_dir = tmp_path_factory.mktemp(f"moments-{keep}")
        run_yade_job("laws_pair", {"scenes": _scenes(keep)}, run_dir, timeout_s=600)
        out[keep] = read_json(run_dir, "results.json")
    return out


def _moments(res):
    mb = np.sqrt(sum(np.asarray(res["mb" + c]) ** 2 for c in "xyz"))
    mt = np.sqrt(sum(np.asarray(res["mt" + c]) ** 2 for c in "xyz"))
    return np.asarray(res["t"]), mb, mt, np.asarray(res["alive"])


@pytest.mark.engine
@pytest.mark.usefixtures("yade_available")
def test_moments_removed_when_the_bond_breaks_in_shear_and_kept_with_the_option(moment_runs):
    for keep in (False, True):
        res = moment_runs[keep]["shear_break"]
        assert [b[4] for b in res["breaks"]] == [3], "one contact bond, failed in shear"
        t_break = res["breaks"][0][0]
        t, mb, mt, alive = _moments(res)
        assert np.all(alive == 1)  # compressed: the contact lives on as a frictional one
        before = t < t_break - (K + 1) * DT_S  # before the pass that recorded the failure
        assert mb[before][-1] > 1e-4 and mt[before][-1] > 1e-4  # both moments built up while bonded
        after = t > t_break + (K + 1) * DT_S  # the next law pass has run
        if keep:
            assert np.all(mb[after] > 0.5 * mb[before][-1]) and np.all(mt[after] > 0.5 * mt[before][-1])
            assert mb[-1] > mb[before][-1] and mt[-1] > mt[before][-1]  # still rotating: still growing
        else:
            assert np.all(mb[after] == 0.0) and np.all(mt[after] == 0.0)  # zero, and stays zero


@pytest.mark.engine
@pytest.mark.usefixtures("yade_available")
@pytest.mark.parametrize("scene", ["never_bonded", "new_contact"])
def test_contacts_without_a_bond_carry_no_moment_unless_the_option(moment_runs, scene):
    for keep in (False, True):
        res = moment_runs[keep][scene]
        assert res["ext"]["breakage"]["bonds_initial"] == 0 and not res["breaks"]
        t, mb, mt, alive = _moments(res)
        touching = (alive == 1) & (np.asarray(res["un"], float) > 0)  # (un is None while apart)
        assert touching[-1], "the spheres overlap at the end"
        if keep:
            assert mb[-1] > 1e-4 and mt[-1] > 1e-4
        else:
            assert np.all(mb == 0.0) and np.all(mt == 0.0)
