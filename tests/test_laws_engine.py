"""The contact-law extension inside YADE: closed-form checks, stock contacts, checkpoints, the guard."""

import numpy as np
import pytest

from pavedem.errors import RunFailedError
from pavedem.yade_scripts import run_yade_job
from pavedem.yade_scripts import verify_laws as V
from pavedem.yade_scripts.reader import read_csv, read_json
from pavedem.yade_scripts.runner import run_job
from pavedem.yade_scripts.writer import write_job

pytestmark = pytest.mark.engine

# scenes of the verification suite run here (quick sizes); the rest run in `pavedem verify laws`
SCENES = (
    "creep_normal",
    "relaxation",
    "bending",
    "pb_stiffness",
    "pb_tension",
    "pb_shear",
    "pb_bending",
    "pb_combined",
    "pb_post_failure",
    "linear",
    "new_contact",
    "burgers_bond_tension",
    "burgers_bond_shear",
    "burgers_no_tension",
    "burgers_slider",
)


@pytest.fixture(scope="module")
def quick_results(tmp_path_factory):
    params = {n: s for n, s in V.scene_params(ramp=5000, span=0.06).items() if n in SCENES}
    return params, V._run_scenes(params, None, tmp_path_factory.mktemp("laws") / "quick")


@pytest.mark.parametrize("name", SCENES)
def test_two_sphere_scene_matches_closed_form(quick_results, name):
    params, results = quick_results
    p = dict(params[name], record_every=params[name].get("record_every", 10))
    rows = V.checks_for(name, dict(results[name], record_every=p["record_every"]), p)
    assert rows
    for quantity, expected, obtained, _ in rows:
        assert obtained == pytest.approx(expected, rel=V.TOL), f"{name}: {quantity}"


BURGERS = {
    "kind": "burgers",
    "km_n_m": 1e5,
    "cm_ns_m": 1e3,
    "kk_n_m": 5e4,
    "ck_ns_m": 5e2,
    "ns_ratio": 2.0,
    "moments": True,
    "normal_strength_n": {"kind": "weibull", "shape": 1.1, "scale": 0.5},
    "friction": 0.5,
}
PBOND = {
    "kind": "pbond",
    "emod_pa": 1e8,
    "kratio": 2.5,
    "friction": 0.5,
    "bond_emod_pa": 5e7,
    "bond_kratio": 2.0,
    "tensile_pa": {"kind": "normal", "mean": 1e5, "sd": 5e4},
    "cohesion_pa": 5e4,
}
LAWS = {"pairs": {"mortar-mortar": [{"model": BURGERS, "ratio": 2}, {"model": PBOND, "ratio": 8}]}}


def _block(**kw):
    p = {
        "n": 5,
        "radius_m": 0.005,
        "overlap": 1e-3,
        "dt_s": 1e-5,
        "strain_rate_1_s": 0.5,
        "shear_rate_1_s": 1.0,
        "steps": 4000,
        "k": 20,
        "laws": LAWS,
        "aggregate_layers": 2,
    }
    p.update(kw)
    return p


def _contacts(run_dir):
    return {(int(r[0]), int(r[1])): np.array(r[2:]) for r in read_json(run_dir, "block.json")["contacts"]}


def test_extension_leaves_stock_contacts_untouched(tmp_path):
    # every body is driven kinematically, so a contact's force depends on its own law only
    run_yade_job("laws_block", _block(), tmp_path / "ext")
    run_yade_job("laws_block", _block(laws=None), tmp_path / "stock")
    ext, stock = _contacts(tmp_path / "ext"), _contacts(tmp_path / "stock")
    n = 5
    aggregate = {i for i in range(n**3) if i % n < 2}  # the first two x-layers: no law for their pairs
    unowned = [c for c in stock if c[0] in aggregate or c[1] in aggregate]
    owned = [c for c in stock if c not in unowned and c in ext]
    assert unowned and owned
    for c in unowned:
        assert np.array_equal(ext[c], stock[c]), c
    assert any(not np.allclose(ext[c], stock[c]) for c in owned)  # the extension did act on its own contacts
    block = read_json(tmp_path / "ext", "block.json")
    summary = block["ext"]
    assert summary["breakage"]["total"] > 0  # failures happened and were recorded
    assert summary["n_passes"] > 0 and block["gc_enabled"]  # each pass resumed the garbage collector
    table = read_csv(tmp_path / "ext", "bond_breakage.csv")
    assert len(table["mode"]) == summary["breakage"]["total"]
    assert set(table["mode"].tolist()) <= {2.0, 3.0}


def test_checkpoint_resume_continues_the_same_physics(tmp_path):
    p = _block(steps=12000, chunk_steps=500)
    run_yade_job("laws_block", p, tmp_path / "ref")
    write_job(tmp_path / "cut", "laws_block", p, checkpoint_interval_s=0.2)
    killed = run_job(tmp_path / "cut", kill_on_record="checkpoint")
    assert not (tmp_path / "cut" / "block.json").exists(), "the run was meant to be cut before its end"
    assert (tmp_path / "cut" / "checkpoint.json").exists()
    resumed = run_job(tmp_path / "cut")
    assert any(r["kind"] == "resumed" for r in resumed.records)
    a, b = read_json(tmp_path / "ref", "block.json"), read_json(tmp_path / "cut", "block.json")
    assert a["iter"] == b["iter"]
    assert a["breaks"] == b["breaks"]
    assert a["burgers_unp_sum"] == pytest.approx(b["burgers_unp_sum"], rel=1e-12, abs=1e-18)
    ca, cb = _contacts(tmp_path / "ref"), _contacts(tmp_path / "cut")
    assert ca.keys() == cb.keys()
    for c in ca:
        assert np.allclose(ca[c], cb[c], rtol=1e-9, atol=1e-12), c
    del killed


def test_force_guard_names_the_contact(tmp_path):
    with pytest.raises(RunFailedError) as err:
        run_yade_job("laws_block", _block(steps=200, ext_options={"force_bound_n": 1e-9}), tmp_path / "guard")
    msg = str(err.value)
    assert "contact force out of bounds" in msg and "'id1'" in msg and "'id2'" in msg


@pytest.mark.usefixtures("yade_available")
def test_contact_that_separates_and_touches_again_between_passes_gets_the_law_back(tmp_path):
    # YADE keeps the Interaction of two spheres that part within the detection distance and
    # gives it a new stock CohFrictPhys when they touch again; the next law pass must notice
    # (iterMadeReal changed) and set the pair's model again (issue 13: rollers kept stock physics),
    # keeping the force the contact has (a jump to the law's stiffness rang the dfos beam)
    k, dt, v = 400, V.DT_S, 2e-3
    segments = [[100, 0.0, -v / 2], [100, 0.0, v], [100, 0.0, -v], [300, 0.0, -v / 4]]  # in, out, in, on in
    scene = {
        "scenario": "path",
        "model_key": "linear",
        "linear": V.LINEAR,
        "k": k,
        "dt_s": dt,
        "record_every": 1,
        "segments": segments,
        "ext_options": {"readopt": "all"},
    }  # (default: none)
    scenes = {
        "recontact": scene,
        "default": dict(scene, ext_options=None),
        # the extension's state saved and restored (the checkpoint format) after the re-touch, before the pass
        "round-trip": dict(scene, state_round_trip_step=350),
    }
    run_yade_job("laws_pair", {"scenes": scenes}, tmp_path, timeout_s=600)
    both = read_json(tmp_path, "results.json")
    res = both["recontact"]
    t, alive = np.asarray(res["t"]), np.asarray(res["alive"])
    un, fn = np.asarray(res["un"], float), np.asarray(res["fn"], float)
    law_kn = V._kl(V.LINEAR)  # E pi r^2 / (2 r): 1.57e6 N/m
    stock_kn = 1e8 * V.R_M  # CohFrictMat young r for equal spheres: 1e6 N/m
    steps = np.rint(t / dt).astype(int)
    assert np.any(alive[(steps > 120) & (steps < 280)] == 0), "the spheres part in the middle"
    before = (steps > 310) & (steps < k - 5) & (alive == 1)
    after = (steps > k + 5) & (alive == 1)
    assert np.all(un[before] > 0), "they touch again before the next pass"
    assert np.polyfit(un[before], fn[before], 1)[0] == pytest.approx(stock_kn, rel=1e-3)  # YADE's fresh stock physics
    assert np.polyfit(un[after], fn[after], 1)[0] == pytest.approx(law_kn, rel=1e-3)  # the law's, from the pass on
    touching = (steps > 310) & (alive == 1)
    step_force = np.abs(np.diff(fn[touching]))
    assert step_force.max() < 1.5 * law_kn * np.abs(np.diff(un[touching])).max()  # no jump at the pass
    # a checkpoint between the re-make and the pass keeps what was adopted when (iterMadeReal at adoption)
    rt = both["round-trip"]
    rt_steps = np.rint(np.asarray(rt["t"]) / dt).astype(int)
    rt_after = (rt_steps > k + 5) & (np.asarray(rt["alive"]) == 1)
    rt_un, rt_fn = np.asarray(rt["un"], float)[rt_after], np.asarray(rt["fn"], float)[rt_after]
    assert np.polyfit(rt_un, rt_fn, 1)[0] == pytest.approx(law_kn, rel=1e-3)
    # by default no re-made contact is re-adopted (see LAWS.md): this one keeps YADE's stock physics
    d = both["default"]
    later = (np.rint(np.asarray(d["t"]) / dt).astype(int) > k + 5) & (np.asarray(d["alive"]) == 1)
    assert np.polyfit(np.asarray(d["un"], float)[later], np.asarray(d["fn"], float)[later], 1)[0] == pytest.approx(
        stock_kn, rel=1e-3
    )
