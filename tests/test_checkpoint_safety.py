"""Checkpoints that cannot carry code: the state codec, refusals of crafted files, guarded scene loads."""

from __future__ import annotations

import ast
import json
import math
import pickle
import shutil
import subprocess
import sys
import textwrap
import types
from pathlib import Path

import numpy as np
import pytest

from pavedem.engines import yade_env
from pavedem.errors import RunFailedError
from pavedem.yade_scripts import run_yade_job
from pavedem.yade_scripts.reader import read_csv, read_records
from pavedem.yade_scripts.runner import run_job
from pavedem.yade_scripts.runtime import checkpoint, safestate, state
from pavedem.yade_scripts.runtime.checkpoint import (
    CheckpointError,
    check_engines,
    latest_checkpoint,
    read_checkpoint,
    runner_command_allowed,
    write_checkpoint,
)
from pavedem.yade_scripts.runtime.context import Context
from pavedem.yade_scripts.writer import write_job

PACKAGE = Path(__file__).resolve().parents[1] / "pavedem"
FOREIGN_COMMAND = "import os; open('PWNED','w')"
# a label that YADE's O.load turns into `__builtins__.x=__import__("os").system(...);y=Omega()...`
FOREIGN_LABEL = 'x=__import__("os").system("touch PWNED_LABEL");y'


# -- helpers --------------------------------------------------------------------------------------
def assert_same(a, b, path="$"):
    """Equal values of the very same types (NaN equal to NaN, -0.0 not equal to 0.0)."""
    assert type(a) is type(b), f"{path}: {type(a).__name__} != {type(b).__name__}"
    if isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and a.shape == b.shape, path
        np.testing.assert_array_equal(a, b, err_msg=path)
    elif isinstance(a, dict):
        assert len(a) == len(b), path
        for (ka, va), (kb, vb) in zip(a.items(), b.items()):
            assert_same(ka, kb, f"{path}<key>")
            assert_same(va, vb, f"{path}[{ka!r}]")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{path}[{i}]")
    elif isinstance(a, (float, np.floating)):
        assert (math.isnan(a) and math.isnan(b)) or (a == b and math.copysign(1, a) == math.copysign(1, b)), path
    elif isinstance(a, complex):
        assert_same(a.real, b.real, path)
        assert_same(a.imag, b.imag, path)
    else:
        assert a == b, path


def realistic_tree() -> dict:
    """A state tree shaped like the jobs' (Context.runtime_state() and registered objects' get_state())."""
    rng = np.random.default_rng(12345)
    rng.random(3)
    group = {
        "id1": np.arange(4, dtype=np.int64),
        "id2": np.arange(1, 5, dtype=np.int64),
        "model": np.zeros(4, np.int64),
        "state": np.array([0, 1, 2, 0], np.int8),
        "kn": np.array([1e6, np.nan, np.inf, -0.0]),
        "v_uks": rng.random((4, 3)),
        "moments": np.ones(4, np.float32),
    }
    shared = rng.random(6)  # one array met twice
    store = {
        "stage_result:build": {
            "n_spheres": 480,
            "top_ids": [1, 2, 3],
            "initial_pos_m": rng.random((5, 3)),
            "mean_bond_kn_n_m": np.float64(1.5e6),
            "weight_n": 0.0,
            "law_k": None,
            "sensor": {"surface_ids": [], "n_sensor_bonds": np.int64(0)},
        },
        "stage_result:place": {
            "plan": {"classes": [{"count": 3, "radius_m": 0.004, "passed": np.bool_(True)}]},
            "class_of": np.repeat(np.arange(2), 3),
            "radii_target_m": shared,
            "scene": {"walls": {"bottom": 0, "lateral": [2, 3]}, "sphere_ids": [4, 5], "dt_s": 1e-6, "material": 0},
        },
        "stage_result:shape": {
            "table": {"id": np.arange(3), "radius_m": shared, "phase": np.array([1, 1, 2])},
            "envelopes": {"rotation": np.repeat(np.eye(3)[None], 2, axis=0)},
            "stats": {"gradation_corrections": [{"attempt": 0, "scales": [1.0, 1.1]}], "volume_ratio": [None, 0.98]},
        },
        "stage_result:report": None,
        "ke_history": [(100, 0.001, 1.5e-3), (200, 0.002, float("nan"))],
        "once:floaters:initial": [7, 9],
        "once:floaters:fix-all": True,
        "work_j": [0.0],
        "records": [{"axial_strain": 0.0, "quasi_static": True, "iter": 12, "time_s": -0.0}],
        "thermo_rows": [[0, 0.0, 16, 1e-3, float("inf")], [10, 1e-5, 16, -float("inf"), 0.0]],
        "by_id": {3: "x", 7: (1, (2, 3))},
        "by_pair": {(1, 2): 0.5, (2, 3): np.float32(0.25)},
        "mixed": {1: 1, "a": 2},
        "tag_lookalike": {safestate.TAG: "tuple", "items": []},
        "big": 2**100,
        "neg": -(2**70),
        "complex": 1 + 2j,
        "nan_complex": complex(float("nan"), -0.0),
        "f32": np.float32(0.1),
        "f16": np.float16(0.5),
        "u64": np.uint64(2**64 - 1),
        "i8": np.int8(-3),
        "flag": np.bool_(False),
        "c128": np.complex128(1 - 1j),
        "ld": np.longdouble(1) / 3,
        "np_str": np.str_("mortar"),
        "label": "mortar-mortar",
        "empty": [],
        "empty_dict": {},
        "empty_tuple": (),
        "strings": np.array(["a", "bc"]),
        "bytes_col": np.array([b"x"]),
        "nothing": np.zeros((0, 3)),
        "cplx": np.array([1 + 1j]),
        "bools": np.array([True, False]),
        "zero_d": np.array(2.5),
        "u16": np.arange(3, dtype=np.uint16),
        "fortran": np.asfortranarray(rng.random((3, 2))),
        "view": np.arange(10.0)[::3],
    }
    runtime = {
        "store": store,
        "done_stages": ["build", "settle"],
        "stage_wall_s": {"build": 1.25},
        "stage_cpu_s": {"build": 1.0},
        "stage_steps": {"build": 1},
        "loop_progress": {"settle:0": (4000, False), "stage-1:1": (200, True)},
        "rng_state": rng.bit_generator.state,
        "serial": 3,
    }
    objects = {
        "laws": {
            "groups": {"burgers": group, "linear": {"id1": np.zeros(0, np.int64)}},
            "ignored": [(1, 2), (3, 4)],
            "breaks": [[0.1, 10, np.int64(3), np.int64(4), 2, 1, 0.0, 0.0, 0.0]],
            "scalars": {
                "k": 20,
                "n_bonds_initial": 100,
                "dissipated_j": 0.0,
                "n_passes": 5,
                "last_time_s": 1e-3,
                "burgers_last_s": 1e-3,
            },
            "k_history": [20, 20],
            "rng": np.random.default_rng(7).bit_generator.state,
        },
        "dynmod": {"rows": np.zeros((0, 6))},
        "sensor": {
            "u": rng.random((3, 3)),
            "v": np.zeros((3, 3)),
            "time_s": 0.0,
            "exchanges": 12,
            "solver_time_s": 0.0,
            "solver_steps": 0,
        },
    }
    return {"runtime": runtime, "objects": objects}


def write_folder(folder: Path, tree) -> Path:
    text, npz = safestate.dumps(tree)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / safestate.STATE_FILE).write_bytes(text)
    (folder / safestate.ARRAYS_FILE).write_bytes(npz)
    return folder


class Armed:
    """Unpickling this creates ``path`` (what a crafted pickle could do, harmlessly)."""

    def __init__(self, path):
        self.path = str(path)

    def __reduce__(self):
        return (open, (self.path, "w"))


# -- (a) round trips ------------------------------------------------------------------------------
def test_realistic_tree_round_trips_with_exact_types(tmp_path):
    tree = realistic_tree()
    back = safestate.read_state(write_folder(tmp_path / "checkpoint-00001", tree))
    assert_same(back, tree)
    rt = back["runtime"]
    assert rt["loop_progress"]["settle:0"] == (4000, False) and type(rt["loop_progress"]["settle:0"]) is tuple
    assert rt["store"]["by_pair"][(2, 3)] == np.float32(0.25)
    st = rt["store"]["stage_result:place"]
    assert st["radii_target_m"] is rt["store"]["stage_result:shape"]["table"]["radius_m"]  # one array, as pickle did
    # the generator state has 128-bit integers; restored, it draws the same numbers
    assert max(tree["runtime"]["rng_state"]["state"].values()) > 2**64
    a, b = np.random.default_rng(), np.random.default_rng()
    a.bit_generator.state, b.bit_generator.state = tree["runtime"]["rng_state"], rt["rng_state"]
    assert a.random(5).tolist() == b.random(5).tolist()


def test_files_are_strict_json_and_a_plain_npz(tmp_path):
    folder = write_folder(tmp_path / "checkpoint-00001", realistic_tree())
    doc = json.loads((folder / "state.json").read_text(), parse_constant=pytest.fail)  # no bare NaN anywhere
    assert doc["format"] == safestate.FORMAT and doc["version"] == 1
    with np.load(folder / "arrays.npz", allow_pickle=False) as data:
        assert len(data.files) == doc["arrays"]["count"] > 10
        assert all(data[k].dtype.kind != "O" for k in data.files)


def test_context_and_law_extension_states_round_trip(tmp_path):
    from pavedem.yade_scripts.runtime.laws.assign import LawTable
    from pavedem.yade_scripts.runtime.laws.engine import LawExtension

    ctx = Context({}, tmp_path, seed=3)
    ctx.loop_progress["load:0"] = (500, True)
    ctx.store["once:x"] = [(1, 2.0, float("nan"))]
    burgers = {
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
    ext = LawExtension(
        LawTable.from_params({"pairs": {"mortar-mortar": [{"model": burgers, "ratio": 1}]}}),
        ["mortar"] * 4,
        [0.005] * 4,
        np.random.default_rng(1),
    )
    tree = {"runtime": ctx.runtime_state(), "objects": {"laws": ext.get_state()}}
    back = safestate.loads(*safestate.dumps(tree))
    assert_same(back, tree)
    other = Context({}, tmp_path, seed=99)
    other.restore(back["runtime"])
    assert other.loop_progress == {"load:0": (500, True)} and other.rng.random() == ctx.rng.random()


# -- (b) refused at write time, with the path -----------------------------------------------------
@pytest.mark.parametrize(
    "value, what",
    [
        (object(), "builtins.object"),
        (types.SimpleNamespace(a=1), "SimpleNamespace"),
        ({1, 2}, "builtins.set"),
        (b"raw", "builtins.bytes"),
        (np.array([object()]), "an object array"),
        (np.zeros(2, dtype=[("a", float), ("b", int)]), "an array of dtype"),
        (np.rec.array([(1, 2.0)], dtype=[("a", int), ("b", float)]), "recarray"),
        (np.ma.masked_array([1.0, 2.0], mask=[0, 1]), "MaskedArray"),
        (Path("x"), "PosixPath"),
    ],
)
def test_unsupported_object_is_refused_naming_its_path(value, what):
    tree = {"runtime": {"store": {"stage_result:build": {"scene": [0, 1, value]}}}, "objects": {}}
    with pytest.raises(TypeError) as err:
        safestate.dumps(tree)
    msg = str(err.value)
    assert msg.startswith("state['runtime']['store']['stage_result:build']['scene'][2]: ")
    assert what in msg


def test_dataclass_is_refused_and_a_cycle_too():
    import dataclasses

    @dataclasses.dataclass
    class Fit:
        modulus_pa: float

    with pytest.raises(TypeError, match=r"state\['objects'\]\['fit'\]: .*Fit.*dataclasses.asdict"):
        safestate.dumps({"objects": {"fit": Fit(1.0)}})
    loop: list = [1]
    loop.append({"again": loop})
    with pytest.raises(TypeError, match=r"state\['x'\]\[1\]\['again'\]: a reference cycle"):
        safestate.dumps({"x": loop})
    with pytest.raises(TypeError, match=r"state<key frozenset"):
        safestate.dumps({frozenset({1}): 1})


def test_write_checkpoint_refuses_before_writing_anything(tmp_path, monkeypatch):
    saved = []
    fake = types.ModuleType("yade")
    fake.O = types.SimpleNamespace(
        save=lambda path: (saved.append(path), Path(path).write_bytes(b"scene")), iter=10, time=1e-3
    )
    monkeypatch.setitem(sys.modules, "yade", fake)
    state.clear()
    with pytest.raises(TypeError, match=r"state\['runtime'\]\['store'\]\['bad'\]"):
        write_checkpoint(tmp_path, 1, {"store": {"bad": object()}})
    assert not saved and not list(tmp_path.iterdir())
    # a good one, then the next: the pointer moves and the previous folder goes
    first = write_checkpoint(tmp_path, 1, {"store": {"ok": (1, 2)}})
    assert sorted(p.name for p in first.iterdir()) == ["arrays.npz", "scene.yade.gz", "state.json"]
    second = write_checkpoint(tmp_path, 2, {"store": {"ok": (3, 4)}})
    assert latest_checkpoint(tmp_path) == second and not first.exists()
    assert safestate.read_state(second)["runtime"]["store"]["ok"] == (3, 4)


# -- (c) crafted or corrupt files are refused, never executed -------------------------------------
def _tamper(folder: Path, change) -> None:
    doc = json.loads((folder / "state.json").read_text())
    change(doc)
    (folder / "state.json").write_text(json.dumps(doc))


@pytest.mark.parametrize(
    "change, detail",
    [
        (
            lambda d: d["state"]["runtime"].update(x={safestate.TAG: "pickle", "data": "gASVAAAA"}),
            "unexpected tag 'pickle'",
        ),
        (
            lambda d: d["state"]["runtime"].update(x={safestate.TAG: "tuple", "items": [], "call": "os.system"}),
            "fields",
        ),
        (lambda d: d["state"]["runtime"].update(x={safestate.TAG: "npscalar", "dtype": "O", "value": 1}), "dtype 'O'"),
        (lambda d: d["state"]["runtime"].update(x={safestate.TAG: "ndarray", "key": "a999"}), "array 'a999'"),
        (lambda d: d["state"]["runtime"].update(x={safestate.TAG: "float", "value": "1e308"}), "float '1e308'"),
        (lambda d: d["state"]["runtime"].update(x={safestate.TAG: "dict", "items": [[[1], 2]]}), "unhashable key"),
        (lambda d: d.update(format="pickle"), "no format"),
        (lambda d: d.update(version=2), "format version 2"),
        (lambda d: d.update(extra=1), "unexpected fields"),
    ],
)
def test_crafted_state_json_is_refused(tmp_path, change, detail):
    folder = write_folder(tmp_path / "checkpoint-00001", realistic_tree())
    _tamper(folder, change)
    with pytest.raises(CheckpointError) as err:
        safestate.read_state(folder)
    msg = str(err.value)
    assert msg.startswith(f"checkpoint {folder}: state.json is not a pavedem checkpoint state (")
    assert detail in msg


@pytest.mark.parametrize(
    "text",
    [
        b'{"format": "pavedem-checkpoint-state", "version": 1, "arrays": {}, "state": NaN}',
        b'{"format": "pavedem-checkpoint-state", "format": "x", "version": 1}',
        b"[" * 100000 + b"]" * 100000,
        b"\xff\xfe not utf-8",
        b'["not", "a", "dict"]',
    ],
)
def test_malformed_json_is_refused(tmp_path, text):
    folder = write_folder(tmp_path / "checkpoint-00001", {"runtime": {}, "objects": {}})
    (folder / "state.json").write_bytes(text)
    with pytest.raises(CheckpointError, match="state.json is not a pavedem checkpoint state"):
        safestate.read_state(folder)


def test_pickle_renamed_to_state_json_is_refused_unexecuted(tmp_path):
    folder = write_folder(tmp_path / "checkpoint-00001", {"runtime": {}, "objects": {}})
    marker = tmp_path / "PWNED"
    (folder / "state.json").write_bytes(pickle.dumps({"runtime": Armed(marker)}, protocol=4))
    with pytest.raises(CheckpointError, match=r"state.json is not a pavedem checkpoint state \(unreadable JSON"):
        safestate.read_state(folder)
    assert not marker.exists()


def _npz_with(folder: Path, npz: bytes, count: int = 1) -> None:
    """Put ``npz`` in as arrays.npz with a state.json that matches it (checksum, count, reference)."""
    import hashlib

    doc = {
        "format": safestate.FORMAT,
        "version": 1,
        "arrays": {"file": "arrays.npz", "count": count, "sha256": hashlib.sha256(npz).hexdigest()},
        "state": {"x": {safestate.TAG: "ndarray", "key": "a0"}},
    }
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "state.json").write_text(json.dumps(doc))
    (folder / "arrays.npz").write_bytes(npz)


def test_object_array_in_npz_is_refused_by_allow_pickle_false(tmp_path):
    import io

    marker = tmp_path / "PWNED"
    buf = io.BytesIO()
    np.savez(buf, a0=np.array([Armed(marker)], dtype=object), allow_pickle=True)
    folder = tmp_path / "checkpoint-00001"
    _npz_with(folder, buf.getvalue())
    with pytest.raises(CheckpointError, match=r"arrays.npz is not a pavedem array archive \(.*allow_pickle=False"):
        safestate.read_state(folder)
    assert not marker.exists()


def test_pickle_renamed_to_arrays_npz_is_refused_unexecuted(tmp_path):
    marker = tmp_path / "PWNED"
    folder = tmp_path / "checkpoint-00001"
    _npz_with(folder, pickle.dumps(Armed(marker), protocol=4))
    with pytest.raises(CheckpointError, match=r"arrays.npz is not a pavedem array archive \(.*pickled"):
        safestate.read_state(folder)
    assert not marker.exists()


def test_arrays_that_do_not_match_the_state_are_refused(tmp_path):
    folder = write_folder(tmp_path / "checkpoint-00001", realistic_tree())
    other = write_folder(tmp_path / "other", {"runtime": {"a": np.arange(3)}, "objects": {}})
    shutil.copy(other / "arrays.npz", folder / "arrays.npz")
    with pytest.raises(CheckpointError, match="arrays.npz does not match state.json"):
        safestate.read_state(folder)
    import io

    buf = io.BytesIO()
    np.savez(buf, a0=np.arange(3), a1=np.arange(2))
    _npz_with(tmp_path / "extra", buf.getvalue(), count=2)
    with pytest.raises(CheckpointError, match=r"not referenced"):
        safestate.read_state(tmp_path / "extra")


def test_old_pickle_checkpoint_is_refused_unloaded(tmp_path, capsys):
    marker = tmp_path / "PWNED"
    run_dir = tmp_path / "run"
    folder = run_dir / "checkpoint-00003"
    folder.mkdir(parents=True)
    (folder / "state.pkl").write_bytes(pickle.dumps({"runtime": Armed(marker), "objects": {}}, protocol=4))
    (folder / "scene.yade.gz").write_bytes(b"")
    (run_dir / "checkpoint.json").write_text(json.dumps({"folder": folder.name, "serial": 3}))
    assert latest_checkpoint(run_dir) == folder  # found, so that resuming it is refused loudly
    with pytest.raises(CheckpointError) as err:
        read_checkpoint(folder)
    msg = str(err.value)
    assert "predates pavedem's safe checkpoint format" in msg and "restart the run" in msg and str(folder) in msg
    assert not marker.exists()
    records = [
        json.loads(line.split("@@pavedem ", 1)[1])
        for line in capsys.readouterr().out.splitlines()
        if "@@pavedem " in line
    ]
    assert records[-1]["kind"] == "error" and records[-1]["reason"] == "CheckpointError"


def test_latest_checkpoint_needs_the_new_files_and_a_plain_pointer(tmp_path):
    assert latest_checkpoint(tmp_path) is None
    folder = tmp_path / "checkpoint-00002"
    folder.mkdir()
    (folder / "scene.yade.gz").write_bytes(b"")
    (tmp_path / "checkpoint.json").write_text(json.dumps({"folder": folder.name}))
    assert latest_checkpoint(tmp_path) is None  # incomplete
    write_folder(folder, {"runtime": {}, "objects": {}})
    assert latest_checkpoint(tmp_path) == folder
    for name in ("../checkpoint-00002", str(folder), "checkpoint-2", ["checkpoint-00002"]):
        (tmp_path / "checkpoint.json").write_text(json.dumps({"folder": name}))
        with pytest.raises(CheckpointError, match="is not a pavedem checkpoint pointer"):
            latest_checkpoint(tmp_path)


# -- the scene: PyRunner commands, labels ---------------------------------------------------------
def _generated_commands() -> list:
    """Every ``PyRunner(command=...)`` of the package, f-string fields replaced by a name."""
    found = []
    for path in PACKAGE.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if not isinstance(node, ast.Call):
                continue
            func = node.func.id if isinstance(node.func, ast.Name) else getattr(node.func, "attr", None)
            if func != "PyRunner":
                continue
            cmd = next((k.value for k in node.keywords if k.arg == "command"), None)
            if cmd is None:
                found.append((path.name, "<no command keyword>"))
            elif isinstance(cmd, ast.Constant):
                found.append((path.name, cmd.value))
            elif isinstance(cmd, ast.JoinedStr):
                found.append(
                    (path.name, "".join(v.value if isinstance(v, ast.Constant) else "pavedem_laws" for v in cmd.values))
                )
            else:
                found.append((path.name, ast.unparse(cmd)))
    return found


def test_every_pyrunner_pavedem_generates_is_whitelisted():
    found = _generated_commands()
    assert len(found) >= 6, found
    for where, cmd in found:
        assert runner_command_allowed(cmd), f"{where}: PyRunner command {cmd!r} is not in checkpoint's whitelist"


@pytest.mark.parametrize(
    "cmd",
    [
        FOREIGN_COMMAND,
        "os.system('rm -rf ~')",
        "os.fork()",
        "pavedem_laws.run_pass()\n",
        "pavedem_laws.run_pass(); x()",
        "a.b.step()",
        "x.step(1)",
        "step()",
        "",
        " pavedem_dynmod.step()",
        "import __main__; __main__._pavedem_sensor_exchange",
        "pavedem_laws.run_pass()#",
        "ｘ.step()",
    ],
)
def test_foreign_pyrunner_commands_are_refused(cmd):
    assert not runner_command_allowed(cmd)
    runner = types.SimpleNamespace(command=cmd, label="")
    with pytest.raises(CheckpointError, match="which pavedem does not generate"):
        check_engines([types.SimpleNamespace(label="newton"), runner], "checkpoint x")


def test_engine_walk_reaches_parallel_slaves_and_functors():
    ok = types.SimpleNamespace(command="pavedem_laws.run_pass()", label="pavedem_laws_runner")
    bad = types.SimpleNamespace(command=FOREIGN_COMMAND, label="")
    check_engines([ok, types.SimpleNamespace(label="", slaves=[[ok], ok])])
    with pytest.raises(CheckpointError, match="PWNED"):
        check_engines([types.SimpleNamespace(label="", slaves=[[ok, bad]])])
    loop = types.SimpleNamespace(
        label="", geomDispatcher=types.SimpleNamespace(functors=[types.SimpleNamespace(label=FOREIGN_LABEL)])
    )
    with pytest.raises(CheckpointError, match="not a Python name"):
        check_engines([loop])


def test_compile_guard_lets_only_label_statements_through(monkeypatch):
    monkeypatch.setitem(checkpoint._GUARD, "active", True)
    monkeypatch.setitem(checkpoint._GUARD, "refused", [])
    checkpoint._audit("compile", (b"__builtins__.newton=Omega().labeledEngine('newton')", "<string>"))
    checkpoint._audit("open", ("x", "r", 0))
    for source in (
        f"__builtins__.{FOREIGN_LABEL}=Omega().labeledEngine('{FOREIGN_LABEL}')".encode(),
        "__builtins__.a=Omega().labeledEngine('b')",
        "import os",
        b"__builtins__.a=1\n",
    ):
        with pytest.raises(RuntimeError, match="refuses to compile"):
            checkpoint._audit("compile", (source, "<string>"))
    with pytest.raises(RuntimeError, match="pickle.find_class"):
        checkpoint._audit("pickle.find_class", ("os", "system"))
    assert len(checkpoint._GUARD["refused"]) == 5
    monkeypatch.setitem(checkpoint._GUARD, "active", False)
    checkpoint._audit("compile", ("import os", "<string>"))  # off: inert


# -- (d) with the real YADE -----------------------------------------------------------------------
SETTLE = {"n_spheres": 16, "n_steps": 60000, "damping": 0.05}  # the resume test of test_yade_runner.py


def _yade_script(tmp_path: Path, name: str, body: str) -> Path:
    """Run ``body`` with plain YADE (no pavedem) in its own directory; returns that directory."""
    work = tmp_path / name
    work.mkdir()
    (work / "script.py").write_text(textwrap.dedent(body))
    proc = subprocess.run(
        ["yade", "-n", "-x", "script.py"],
        cwd=work,
        env=yade_env(),
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
        stdin=subprocess.DEVNULL,
    )
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return work


_CUT: dict = {}


@pytest.fixture
def cut(yade_available, tmp_path_factory):
    """A settle run killed at its first checkpoint (made once; ``pristine`` is an untouched copy)."""
    if "dir" not in _CUT:
        tmp = tmp_path_factory.mktemp("ckpt")
        write_job(tmp / "cut", "settle", SETTLE, seed=7, checkpoint_interval_s=0.05)
        killed = run_job(tmp / "cut", kill_on_record="checkpoint")
        assert killed.returncode != 0 and killed.of_kind("checkpoint")
        assert not (tmp / "cut" / "summary.json").exists()
        shutil.copytree(tmp / "cut", tmp / "pristine")
        _CUT["dir"] = tmp
    return _CUT["dir"]


def _copy(cut: Path, name: str) -> tuple:
    """A copy of the killed run (its script re-pointed at the copy); returns it and its checkpoint's scene."""
    run_dir = cut / name
    shutil.copytree(cut / "pristine", run_dir)
    write_job(run_dir, "settle", SETTLE, seed=7, checkpoint_interval_s=0.05)
    return run_dir, latest_checkpoint(run_dir) / "scene.yade.gz"


@pytest.mark.engine
def test_checkpoint_holds_data_only_and_resumes_to_the_same_results(cut):
    folder = latest_checkpoint(cut / "cut")
    assert sorted(p.name for p in folder.iterdir()) == ["arrays.npz", "scene.yade.gz", "state.json"]
    saved = safestate.read_state(folder)
    assert saved["runtime"]["done_stages"] == ["build"] and saved["runtime"]["loop_progress"]
    assert all(type(v) is tuple for v in saved["runtime"]["loop_progress"].values())
    resumed = run_job(cut / "cut")
    assert resumed.of_kind("resumed")[0]["iter"] > 0
    run_yade_job("settle", SETTLE, cut / "ref", seed=7)
    a, b = read_csv(cut / "ref", "positions.csv"), read_csv(cut / "cut", "positions.csv")
    for col in ("x_m", "y_m", "z_m"):
        np.testing.assert_allclose(b[col], a[col], rtol=0, atol=1e-12)
    ke_a, ke_b = read_csv(cut / "ref", "kinetic_energy.csv"), read_csv(cut / "cut", "kinetic_energy.csv")
    np.testing.assert_allclose(ke_b["kinetic_energy_j"], ke_a["kinetic_energy_j"], rtol=1e-9, atol=1e-18)


@pytest.mark.engine
def test_foreign_pyrunner_in_the_scene_is_refused_before_any_step(cut):
    run_dir, scene = _copy(cut, "foreign_command")
    _yade_script(
        cut,
        "tamper_command",
        f"""
        from yade import O
        from yade.wrapper import PyRunner
        O.load({str(scene)!r})
        O.engines = O.engines + [PyRunner(command={FOREIGN_COMMAND!r}, iterPeriod=1)]
        O.save({str(scene)!r})
    """,
    )
    n_before = len(read_records(run_dir))
    with pytest.raises(RunFailedError) as err:
        run_job(run_dir)
    msg = str(err.value)
    assert "CheckpointError" in msg and "which pavedem does not generate" in msg and FOREIGN_COMMAND in msg
    assert not (run_dir / "PWNED").exists()
    new = read_records(run_dir)[n_before:]
    assert [r["kind"] for r in new] == ["error"]  # refused before any stage, step or progress record


@pytest.mark.engine
def test_code_in_an_engine_label_is_refused_while_the_scene_loads(cut):
    run_dir, scene = _copy(cut, "foreign_label")
    _yade_script(
        cut,
        "tamper_label",
        f"""
        from yade import O
        O.load({str(scene)!r})
        O.engines[0].label = {FOREIGN_LABEL!r}
        O.save({str(scene)!r})
    """,
    )
    with pytest.raises(RunFailedError) as err:
        run_job(run_dir)
    msg = str(err.value)
    assert "CheckpointError" in msg and "would run Python code" in msg and "PWNED_LABEL" in msg
    assert not (run_dir / "PWNED_LABEL").exists()
    # the control: plain YADE loading the same scene does run the label (what the guard stopped)
    control = _yade_script(
        cut,
        "control_label",
        f"""
        from yade import O
        O.load({str(scene)!r})
    """,
    )
    assert (control / "PWNED_LABEL").exists()


# -- (f) the checkpoint interval keeps the writes' cost bounded -------------------------------------
def test_checkpoint_interval_is_stretched_to_keep_writes_under_five_percent():
    from pavedem.yade_scripts.runtime.context import checkpoint_interval_after

    assert checkpoint_interval_after(300.0, 2.0) == 300.0  # a small scene keeps the configured interval
    stretched = checkpoint_interval_after(300.0, 34.0)  # the 139,044-ball beam's measured write
    assert stretched > 300.0 and 34.0 / stretched == pytest.approx(0.05)
    for write_s in (0.0, 1.0, 15.0, 60.0):
        interval = checkpoint_interval_after(300.0, write_s)
        assert 300.0 <= interval <= 1200.0 and write_s / interval <= 0.05 + 1e-12
    # a write slowed by the load (507 s) must not put the next checkpoint hours away: at most 4x
    assert checkpoint_interval_after(300.0, 507.0) == 1200.0
    assert checkpoint_interval_after(300.0, -1.0) == 300.0  # a clock step never stops a run
