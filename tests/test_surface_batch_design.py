"""Batch plans, batch resume, `pavedem design` and `pavedem analyze orthogonal` on malformed input:
exit 2 naming the field, no traceback, nothing written (the demo case only, no engine)."""

import json

import pytest

from pavedem.analysis.designs import MAX_FULL_FACTORIAL_RUNS, full_factorial
from pavedem.cli import main
from pavedem.errors import InputError

DEMO = "pavedem.batch.demo:run_case"
DESIGN = 'kind = "full"\nfactors = { a = [1.0, 2.0] }\n'


def _plan(folder, batch="", design=DESIGN, base="[base]\na = 1.0\nb = 0.0\n"):
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "plan.toml"
    path.write_text(f'[batch]\nrun_one = "{DEMO}"\n{batch}\n{base}[design]\n{design}')
    return path


def _tree(folder) -> list:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def _refused(argv, capsys, field, folder) -> str:
    """Run ``pavedem ARGV``: exit 2, the message names ``field``, no traceback, ``folder`` unchanged."""
    before = _tree(folder)
    assert main([str(a) for a in argv]) == 2
    out, err = capsys.readouterr()
    assert err.startswith(f"pavedem: {field} = "), err
    assert "Traceback" not in out + err
    assert _tree(folder) == before
    return out + err  # both streams: a dry run prints its plan on stdout


# 1. plan fields of the wrong type
WRONG_TYPES = {
    "seeds-int": ('name = "x"\nseeds = 3', DESIGN, "seeds"),
    "seeds-bool": ('name = "x"\nseeds = [true]', DESIGN, "seeds"),
    "factors-str": ('name = "x"', 'kind = "full"\nfactors = "a"\n', "design.factors"),
    "factor-scalar": ('name = "x"', 'kind = "full"\nfactors = { a = 1.0 }\n', "design.factors.a"),
    "factor-lists": ('name = "x"', 'kind = "full"\nfactors = { a = [[1], [2]] }\n', "design.factors.a"),
    "runs-ints": ('name = "x"', 'kind = "list"\nruns = [1, 2]\n', "design.runs"),
    "keys-str": ('name = "x"', DESIGN + 'keys = "a"\n', "design.keys"),
    "kind-int": ('name = "x"', "kind = 5\nfactors = { a = [1.0, 2.0] }\n", "design.kind"),
    "out_dir-int": ('name = "x"\nout_dir = 5', DESIGN, "batch.out_dir"),
    "seed_key-int": ('name = "x"\nseed_key = 5\nseeds = [1]', DESIGN, "batch.seed_key"),
}


@pytest.mark.parametrize("batch,design,field", WRONG_TYPES.values(), ids=WRONG_TYPES)
def test_plan_fields_of_the_wrong_type_are_refused(tmp_path, capsys, batch, design, field):
    plan = _plan(tmp_path, batch, design)
    _refused(["batch", plan, "--dry-run"], capsys, field, tmp_path)


@pytest.mark.parametrize("content", [b"a = 1.0\n[specimen\n", b"\x00\x01\xff\xfe"], ids=["malformed", "binary"])
def test_unreadable_base_case_is_refused(tmp_path, capsys, content):
    (tmp_path / "case.toml").write_bytes(content)
    plan = _plan(tmp_path, 'name = "x"\nbase_case = "case.toml"', base="")
    err = _refused(["batch", plan, "--dry-run"], capsys, "batch.base_case", tmp_path)
    assert "case.toml" in err and "valid TOML" in err


# 2. corrupt manifests in a batch directory: the run is not done, so it runs again
def test_unreadable_run_manifests_rerun_with_a_warning(tmp_path, capsys):
    design = 'kind = "list"\n[[design.runs]]\nname = "r1"\na = 1.0\n[[design.runs]]\nname = "r2"\na = 2.0\n'
    plan = _plan(tmp_path, 'name = "x"\nout_dir = "out"', design)
    for run, text in (("r1", "{bad"), ("r2", "[1]")):
        (tmp_path / "out" / run).mkdir(parents=True)
        (tmp_path / "out" / run / "manifest.json").write_text(text)
    assert main(["batch", str(plan), "--no-progress"]) == 0
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err and "worker lost" not in out + err
    assert "2 finished, 0 skipped" in out
    for run, text in (("r1", "{bad"), ("r2", "[1]")):
        assert f"{tmp_path / 'out' / run / 'manifest.json'} is not a readable JSON object" in err
        assert (tmp_path / "out" / f"{run}.unreadable" / "manifest.json").read_text() == text  # kept, not deleted
        assert json.loads((tmp_path / "out" / run / "manifest.json").read_text())["status"] == "finished"


# 3. the batch name is one safe directory name
@pytest.mark.parametrize("name", ['"../x"', "5", '""', '"."', '".."', '"a/b"'])
def test_unsafe_batch_names_are_refused(tmp_path, capsys, name):
    plan = _plan(tmp_path / "plans", f"name = {name}")
    _refused(["batch", plan, "--dry-run"], capsys, "batch.name", tmp_path)
    _refused(["batch", plan, "--no-progress"], capsys, "batch.name", tmp_path)  # nothing runs, nothing escapes


# 4. --workers is checked before anything is printed
@pytest.mark.parametrize("extra", [["--dry-run"], ["--no-progress"]])
@pytest.mark.parametrize("option", ["--workers", "--local-cluster"])
def test_zero_workers_are_refused_before_printing(tmp_path, capsys, extra, option):
    plan = _plan(tmp_path, 'name = "x"\nout_dir = "out"')
    err = _refused(["batch", plan, option, "0", *extra], capsys, option, tmp_path)
    assert "runs on" not in err and "runs of" not in err


# 5. full factorials are capped, counted before any run is built
def test_full_factorial_above_the_cap_is_refused(tmp_path, capsys):
    out = tmp_path / "design.csv"
    factors = [f"f{i}=1,2,3" for i in range(1, 12)]  # 3^11 = 177,147 runs
    err = _refused(["design", "full", "--factors", *factors, "--csv", "--out", out], capsys, "factors", tmp_path)
    assert "'f1'" in err and "'f11'" in err and "177,147" in err and "100,000" in err
    factors = [f"f{i}=1,2" for i in range(1, 27)]  # 2^26: never finished before the cap
    err = _refused(["design", "full", "--factors", *factors], capsys, "factors", tmp_path)
    assert "2^26" in err and "67,108,864" in err
    assert len(full_factorial({f"f{i}": list(range(10)) for i in range(5)}).runs) == MAX_FULL_FACTORIAL_RUNS
    with pytest.raises(InputError) as exc:
        full_factorial({f"f{i}": list(range(10)) for i in range(5)} | {"g": [1, 2]})
    assert exc.value.field == "factors"


# 6. a non-finite response is refused like an empty or text cell
@pytest.mark.parametrize("value,row", [("inf", 1), ("-inf", 3)])
def test_non_finite_response_is_refused(tmp_path, capsys, value, row):
    cells = ["1.5", "2.5", "3.5", "4.5"]
    cells[row - 1] = value
    table = tmp_path / "table.csv"
    table.write_text(
        "a,b,y\n" + "".join(f"{a},{b},{y}\n" for (a, b), y in zip([(1, 1), (1, 2), (2, 1), (2, 2)], cells))
    )
    argv = ["analyze", "orthogonal", table, "--response", "y", "--out", tmp_path / "analysis"]
    err = _refused(argv, capsys, "response", tmp_path)
    assert "'y'" in err and f"row {row} holds {value}" in err


# 7. an unknown array is named as such; a missing table before a missing --response
def test_unknown_array_lists_the_known_ones(tmp_path, capsys):
    err = _refused(["design", "L99"], capsys, "design", tmp_path)
    assert "'L99'" in err and "L16(4^5)" in err and "full" in err and "factors = {}" not in err


def test_missing_table_is_named_before_the_response(tmp_path, capsys):
    missing = tmp_path / "nonexist.csv"
    err = _refused(["analyze", "orthogonal", missing], capsys, "table", tmp_path)
    assert str(missing) in err and "--response" not in err
