"""Discovery of the engines (YADE, LIGGGHTS, mpirun): paths, versions, YADE's Python."""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import tempfile
import threading
from dataclasses import asdict, dataclass, field
from functools import cache

from pavedem.engine_env import yade_env
from pavedem.errors import EngineMissingError, SetupError

__all__ = [
    "EngineInfo",
    "require_found",
    "find_yade",
    "find_liggghts",
    "find_mpirun",
    "probe_yade",
    "doctor_report",
    "INSTALL_HINT",
    "popen_engine",
    "wait_or_kill",
    "kill_live_engines",
    "allow_new_engines",
    "require_yade",
    "require_yade_features",
    "yade_version_tuple",
    "MIN_YADE_VERSION",
    "yade_env",
]

INSTALL_HINT = {
    "yade": "sudo apt-get install yade   (Debian/Ubuntu; or run `make setup` in the pavedem checkout)",
    "liggghts": "sudo apt-get install liggghts   (Debian/Ubuntu; or run `make setup` in the pavedem checkout)",
    "mpirun": "sudo apt-get install openmpi-bin",
}


@dataclass
class EngineInfo:
    """One engine executable: its name, path and version (and extra facts)."""

    name: str
    path: str | None
    version: str | None = None
    extra: dict = field(default_factory=dict)

    @property
    def found(self) -> bool:
        return self.path is not None

    def to_dict(self) -> dict:
        d = asdict(self)
        d["found"] = self.found
        return d


def _which(name: str) -> str | None:
    override = os.environ.get(f"PAVEDEM_{name.upper()}")
    if override:
        found = shutil.which(override)  # None for a directory, unlike os.access(X_OK)
        return found or (override if os.path.isfile(override) and os.access(override, os.X_OK) else None)
    return shutil.which(name)


def require_found(info: EngineInfo) -> EngineInfo:
    """``info`` when its executable was found; else EngineMissingError (exit 3) saying where it was looked for."""
    if not info.found:
        variable = f"PAVEDEM_{info.name.upper()}"
        override = os.environ.get(variable)
        if override:  # the user's own path, not PATH, was searched: say so
            raise EngineMissingError(
                info.name,
                f"{variable} = {override!r} is not an executable file; correct or unset it "
                f"(without it {info.name} is looked up on PATH: {INSTALL_HINT[info.name]})",
                where=f"at {variable}",
            )
        raise EngineMissingError(info.name, INSTALL_HINT[info.name])
    return info


@cache
def find_yade(required: bool = True) -> EngineInfo:
    """Path and version of ``yade`` (``PAVEDEM_YADE`` overrides the name)."""
    path = _which("yade")
    info = EngineInfo("yade", path)
    if path:
        out = subprocess.run([path, "--version"], capture_output=True, text=True, timeout=60, env=yade_env()).stdout
        m = re.search(r"Yade version:\s*(\S+)", out)
        info.version = m.group(1) if m else out.strip().splitlines()[0] if out.strip() else None
    return require_found(info) if required else info


@cache
def find_liggghts(required: bool = True) -> EngineInfo:
    """Path and version of ``liggghts`` (``PAVEDEM_LIGGGHTS`` overrides the name)."""
    path = _which("liggghts")
    info = EngineInfo("liggghts", path)
    if path:
        with tempfile.TemporaryDirectory() as tmp:  # liggghts writes log.liggghts into its cwd
            proc = subprocess.run(
                [path, "-h"], capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL, cwd=tmp
            )
        m = re.search(r"LIGGGHTS \(Version ([^,)]+)", proc.stdout + proc.stderr)
        info.version = m.group(1).strip() if m else None
    return require_found(info) if required else info


@cache
def find_mpirun() -> EngineInfo:
    """Path and version of ``mpirun`` if present (never required)."""
    path = _which("mpirun")
    info = EngineInfo("mpirun", path)
    if path:
        proc = subprocess.run([path, "--version"], capture_output=True, text=True, timeout=60)
        first = (proc.stdout or proc.stderr).strip().splitlines()
        info.version = first[0] if first else None
    return info


_PROBE = """
import json, sys
import numpy
try:
    import scipy.spatial; scipy_version, scipy_file = scipy.__version__, scipy.__file__
except Exception:  # ImportError, or a binary mismatch with this numpy (ValueError, AttributeError)
    scipy_version = scipy_file = None
from yade import config
print("@@probe " + json.dumps({"python": sys.version.split()[0], "python_executable": sys.executable,
      "numpy": numpy.__version__, "numpy_file": numpy.__file__, "scipy": scipy_version, "scipy_file": scipy_file,
      "features": list(config.features)}))
"""


@cache
def probe_yade() -> dict:
    """The Python, numpy, scipy and compiled features inside YADE (runs YADE once)."""
    info = find_yade()
    with tempfile.TemporaryDirectory() as tmp:
        script = os.path.join(tmp, "probe.py")
        with open(script, "w") as fh:
            fh.write(_PROBE)
        proc = subprocess.run(
            [info.path, "-n", "-x", "-j1", script], capture_output=True, text=True, timeout=120, cwd=tmp, env=yade_env()
        )
    for line in proc.stdout.splitlines():
        if line.startswith("@@probe "):
            return json.loads(line[len("@@probe ") :])
    raise SetupError(f"yade at {info.path} did not run a probe script: {(proc.stderr or proc.stdout)[-800:]}")


def require_yade_features(*features: str) -> None:
    """Raise SetupError naming the compiled YADE features a run needs but this build lacks."""
    have = set(probe_yade()["features"])
    missing = [f for f in features if f not in have]
    if missing:
        raise SetupError(f"this YADE build lacks the compiled feature(s) {missing}; it has {sorted(have)}")


# The oldest YADE the runtime is verified on: the contact-law extension writes CohFrictPhys's
# ``unp`` offset and incremental shear/moments from Python, and the sensor coupling uses
# ``Ig2_Sphere_PFacet_ScGridCoGeom``; both were checked on Debian's 2023.02a (DESIGN.md).
MIN_YADE_VERSION = (2023, 2)


def yade_version_tuple(version: str | None):
    """``"2023.02a"`` -> (2023, 2); None when the text has no ``YYYY.MM`` (e.g. a git build)."""
    m = re.match(r"\s*(\d{4})\.(\d{1,2})", version or "")
    return (int(m.group(1)), int(m.group(2))) if m else None


def require_yade(features: tuple = ()) -> EngineInfo:
    """The YADE to run, checked: found, at least :data:`MIN_YADE_VERSION`, with ``features``.

    Raises :class:`EngineMissingError` or :class:`SetupError` (exit code 3) with what to do.
    A version that does not read as ``YYYY.MM`` is let through (development builds).
    """
    info = find_yade()
    have = yade_version_tuple(info.version)
    if have is not None and have < MIN_YADE_VERSION:
        need = "%d.%02d" % MIN_YADE_VERSION
        raise SetupError(
            f"YADE {info.version} at {info.path} is older than {need}, the oldest version pavedem's "
            f"contact laws and sensor coupling are verified on; install YADE >= {need} "
            f"({INSTALL_HINT['yade']})"
        )
    if features:
        require_yade_features(*features)
    return info


def doctor_report() -> dict:
    """Everything ``pavedem doctor`` prints, as a JSON-ready dict."""
    import platform

    import numpy

    import pavedem

    yade = find_yade(required=False)
    report = {
        "pavedem": pavedem.__version__,
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "yade": yade.to_dict(),
        "liggghts": find_liggghts(required=False).to_dict(),
        "mpirun": find_mpirun().to_dict(),
    }
    if yade.found:
        have = yade_version_tuple(yade.version)
        report["yade"]["supported"] = have is None or have >= MIN_YADE_VERSION
        report["yade"]["min_version"] = "%d.%02d" % MIN_YADE_VERSION
        try:
            report["yade"]["extra"] = probe_yade()
        except SetupError as exc:
            report["yade"]["extra"] = {"error": str(exc)}
    return report


# engines started by this process and not yet waited for, so that an interrupt in the main thread can
# stop the ones that worker threads wait on (the main thread's own wait kills its engine itself)
_LIVE: set = set()
_LIVE_LOCK = threading.Lock()
_STOPPING = threading.Event()


def kill_live_engines() -> int:
    """Kill the process group of every engine still running, and refuse new ones until
    :func:`allow_new_engines`. For an interrupt while worker threads wait on engines; returns how many."""
    with _LIVE_LOCK:
        _STOPPING.set()
        procs = [p for p in _LIVE if p.poll() is None]
    for proc in procs:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    return len(procs)


def allow_new_engines() -> None:
    """Undo :func:`kill_live_engines`' refusal (once the interrupted work has been wound up)."""
    _STOPPING.clear()


def popen_engine(argv, **kwargs) -> subprocess.Popen:
    """Start an engine in its own session, at the caller's niceness.

    Its own session makes a process group that a timeout or Ctrl-C kills as a whole
    (:func:`wait_or_kill`). On Linux with autogroup scheduling each session is also its own
    scheduling group, weighted by the group's niceness rather than the process's, so
    ``nice pavedem ...`` would not reach the engine; the caller's niceness is therefore
    given to the new group (``/proc/PID/autogroup``; silently skipped where absent).
    ``Popen`` returns after the child's exec, i.e. after its ``setsid``.
    """
    with _LIVE_LOCK:
        if _STOPPING.is_set():
            raise KeyboardInterrupt("engines are being stopped")
        proc = subprocess.Popen(argv, start_new_session=True, **kwargs)
        _LIVE.add(proc)
    niceness = os.nice(0)
    if niceness > 0:
        try:
            with open(f"/proc/{proc.pid}/autogroup", "w") as fh:
                fh.write(f"{niceness}\n")
        except OSError:
            pass
    return proc


def wait_or_kill(proc: subprocess.Popen, timeout_s: float) -> bool:
    """Wait for ``proc`` (started with ``start_new_session=True``); kill its process group on timeout.

    Returns True when the time limit was reached. Any other interruption (Ctrl-C) also
    kills the group, so no engine outlives its driver.
    """
    try:
        proc.wait(timeout=timeout_s)
        return False
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        return True
    except BaseException:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        raise
    finally:
        with _LIVE_LOCK:
            _LIVE.discard(proc)
