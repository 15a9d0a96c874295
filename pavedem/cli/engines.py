"""`pavedem doctor`: which engines this machine has, with versions."""

from __future__ import annotations

from pavedem.engines import INSTALL_HINT, doctor_report, require_yade
from pavedem.yade_scripts.runtime.files import json_dumps

__all__ = ["register"]


def _doctor(args) -> int:
    report = doctor_report()
    if args.json:
        print(json_dumps(report, indent=2))
    else:
        print(f"pavedem {report['pavedem']} (Python {report['python']}, numpy {report['numpy']})")
        for name in ("yade", "liggghts", "mpirun"):
            e = report[name]
            if e["found"]:
                print(f"{name:<9} {e['version'] or '?':<12} {e['path']}")
            else:
                print(f"{name:<9} not found; install with: {INSTALL_HINT[name]}")
        extra = report["yade"].get("extra") or {}
        if "python" in extra:
            print(
                f"  inside yade: Python {extra['python']} ({extra['python_executable']}), numpy {extra['numpy']}, "
                f"scipy {extra['scipy']}"
            )
            print(f"  yade features: {', '.join(extra['features'])}")
    for name in ("yade", "liggghts"):
        if not report[name]["found"]:
            if not args.json:
                from pavedem.engines import EngineInfo, require_found

                require_found(EngineInfo(name, None))  # raises, naming PAVEDEM_<NAME> when that was set
            return 3
    if not report["yade"]["supported"]:
        if not args.json:
            require_yade()  # raises the SetupError that says which version is needed
        return 3
    return 0


def register(sub) -> None:
    p = sub.add_parser("doctor", help="show the engines found (YADE, LIGGGHTS, mpirun) and their versions")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_doctor)
