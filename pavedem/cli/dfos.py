"""`pavedem dfos calibrate` (strain coefficient from a tensile calibration) and `dfos correct`."""

from __future__ import annotations

from pathlib import Path

from pavedem.cli.paths import check_output_path
from pavedem.errors import InputError

__all__ = ["register"]


def _plot_calibration(table, cal, path) -> None:
    """Imposed strain against measured shift per test with the fitted lines (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from pavedem.analysis.atomic import save_png

    strain = table.iloc[:, 0].to_numpy(dtype=float)
    fig, ax = plt.subplots(figsize=(5.2, 4.0))
    for row in cal.per_test:
        shift = table[row["test"]].to_numpy(dtype=float)
        line = ax.plot(shift, strain, "o", ms=4, label=f"{row['test']}: {row['coefficient_ue_per_ghz']:.3f} ue/GHz")
        xs = np.linspace(0.0, shift.min() if shift.min() < 0 else shift.max(), 20)
        ax.plot(xs, row["coefficient_ue_per_ghz"] * xs, "-", lw=0.8, color=line[0].get_color())
    ax.set_xlabel("frequency shift (GHz)")
    ax.set_ylabel("imposed strain (microstrain)")
    ax.set_title(f"DFOS calibration: mean {cal.mean_ue_per_ghz:.3f} ue/GHz (fit through origin)", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_png(fig, path)


def _calibrate(args) -> int:
    from pavedem.analysis.atomic import atomic_write_json, atomic_writer, json_dumps
    from pavedem.analysis.calibration import (
        builtin_calibration_table,
        calibrate_dfos,
        format_calibration,
        read_calibration_table,
    )

    if (args.file is None) == (not args.builtin):
        raise InputError("FILE", args.file, "a calibration CSV or --builtin (exactly one)")
    check_output_path(args.out, "--out", "dir")
    table = builtin_calibration_table() if args.builtin else read_calibration_table(args.file)
    cal = calibrate_dfos(table)
    doc = cal.to_json_dict()
    print(json_dumps(doc) if args.json else format_calibration(cal))
    if args.out:
        out = Path(args.out)
        atomic_write_json(out / "calibration.json", doc)
        import pandas as pd

        with atomic_writer(out / "calibration.csv") as tmp:
            pd.DataFrame(cal.per_test).to_csv(tmp, index=False)
        _plot_calibration(table, cal, out / "calibration.png")
        if not args.json:
            print(f"wrote {out / 'calibration.json'}, {out / 'calibration.csv'}, {out / 'calibration.png'}")
    return 0


def _correct(args) -> int:
    from pavedem.analysis.atomic import atomic_writer
    from pavedem.analysis.calibration import shift_to_strain
    from pavedem.analysis.tables import read_csv_table

    src = Path(args.file)
    columns = [c.strip() for c in args.columns.split(",")] if args.columns is not None else None
    if columns is not None and "" in columns:
        raise InputError("--columns", args.columns, "shift column names separated by commas")
    out = check_output_path(args.out, "--out", "file")
    if out.resolve() == src.resolve():
        raise InputError("--out", str(out), "a file other than the input")
    df = read_csv_table(src, "FILE", "a CSV of OFDR frequency shifts (GHz)")
    flags = {"coefficient_ue_per_ghz": "--coefficient-ue-per-ghz", "correction_factor": "--correction-factor"}
    result = shift_to_strain(
        df, args.coefficient_ue_per_ghz, args.correction_factor, columns, names={**flags, "columns": "--columns"}
    )
    with atomic_writer(out) as tmp:
        result.to_csv(tmp, index=False)
    added = [c for c in result.columns if c not in df.columns]
    print(f"wrote {out}: {len(result)} rows, added {', '.join(added)}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("dfos", help="distributed fibre optic sensor: calibration and strain correction")
    dsub = p.add_subparsers(dest="dfos_command", metavar="SUBCOMMAND", required=True)

    c = dsub.add_parser("calibrate", help="fit the strain coefficient (microstrain per GHz) per test and the mean")
    c.add_argument("file", nargs="?", help="CSV: imposed strain (microstrain), then one shift column (GHz) per test")
    c.add_argument("--builtin", action="store_true", help="use the DFOS study's calibration table (case dfos-4pb)")
    c.add_argument("--json", action="store_true", help="print JSON")
    c.add_argument("--out", help="directory for calibration.json, calibration.csv and calibration.png")
    c.set_defaults(func=_calibrate)

    r = dsub.add_parser("correct", help="convert OFDR frequency shifts to strain and apply a correction coefficient")
    r.add_argument("file", help="CSV of OFDR data: a position column and shift columns in GHz")
    r.add_argument(
        "--coefficient-ue-per-ghz",
        type=float,
        required=True,
        help="strain coefficient from `pavedem dfos calibrate` (microstrain per GHz)",
    )
    r.add_argument(
        "--correction-factor", type=float, help="strain correction coefficient C (reference = C x DFOS strain)"
    )
    r.add_argument("--columns", help="shift columns (default: names ending in _ghz, else all but the first)")
    r.add_argument("--out", required=True, help="output CSV (written atomically)")
    r.set_defaults(func=_correct)
