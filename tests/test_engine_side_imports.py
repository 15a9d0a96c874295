"""Every engine-side module imports under Debian's /usr/bin/python3 -I (what runs inside YADE)."""

from __future__ import annotations

import ast
import pkgutil
import subprocess
import sys
from pathlib import Path

import pytest

import pavedem

ROOT = Path(pavedem.__file__).resolve().parent.parent
SYSTEM_PYTHON = "/usr/bin/python3"
ENGINE_SIDE = ["pavedem.yade_scripts.runtime", "pavedem.fdm", "pavedem.specimen"]


def _modules():
    names = []
    for pkg_name in ENGINE_SIDE:
        pkg_dir = ROOT / pkg_name.replace(".", "/")
        if not pkg_dir.is_dir():
            continue
        names.append(pkg_name)
        names += [m.name for m in pkgutil.walk_packages([str(pkg_dir)], pkg_name + ".")]
    return names


@pytest.mark.skipif(not Path(SYSTEM_PYTHON).exists(), reason="no /usr/bin/python3")
@pytest.mark.parametrize("module", _modules())
def test_imports_under_system_python_isolated(module):
    # -I: isolated mode, no user site, no PYTHONPATH; cwd is the repo root so `pavedem` resolves
    proc = subprocess.run(
        [
            SYSTEM_PYTHON,
            "-I",
            "-c",
            f"import sys; sys.path.insert(0, {str(ROOT)!r}); "
            f"import {module}; import sys; bad = [m for m in ('pandas', 'pydantic', 'matplotlib', "
            f"'tqdm', 'meshio') if m in sys.modules]; assert not bad, bad",
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]


# -- the boundary as structure: what engine-side code may import, anywhere in a module -------
# modules both sides import: the package roots (their driver-side attributes load lazily, on the
# driver only) and three small standard-library modules, checked by the same rule below
SHARED = {"pavedem", "pavedem.yade_scripts", "pavedem.errors", "pavedem.verification", "pavedem.engine_env"}
SHARED_FILES = ("pavedem/errors.py", "pavedem/verification.py", "pavedem/engine_env.py")
THIRD_PARTY_IN_YADE = {"numpy", "scipy", "yade", "minieigen"}  # what Debian's YADE Python has


def _imports(path: Path):
    """Every module an engine-side file imports, at top level or inside functions: (line, name)."""
    tree = ast.parse(path.read_text(), str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            yield node.lineno, node.module


def _allowed(name: str) -> bool:
    top = name.split(".")[0]
    if top in sys.stdlib_module_names or top in THIRD_PARTY_IN_YADE or top in ("__future__", "__main__"):
        return True
    return name in SHARED or any(name == p or name.startswith(p + ".") for p in ENGINE_SIDE)


def _engine_files():
    for pkg_name in ENGINE_SIDE:
        yield from sorted((ROOT / pkg_name.replace(".", "/")).rglob("*.py"))
    yield from (ROOT / f for f in SHARED_FILES)


def test_engine_side_imports_nothing_from_the_driver_side():
    bad = [
        f"{p.relative_to(ROOT)}:{line}: {name}"
        for p in _engine_files()
        for line, name in _imports(p)
        if not _allowed(name)
    ]
    assert not bad, "engine-side code imports driver-side modules:\n" + "\n".join(bad)


def test_the_boundary_check_sees_imports_inside_functions(tmp_path):
    f = tmp_path / "job.py"
    f.write_text(
        "import numpy\n\ndef report():\n    from pavedem.analysis.tables import builtin_table\n    import pandas\n"
    )
    assert [n for _, n in _imports(f) if not _allowed(n)] == ["pavedem.analysis.tables", "pandas"]
