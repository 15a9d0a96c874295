"""`pavedem mesoparams burgers` (Burgers macro to contact), `invert` (calibration lines to parameters) and
`fit-burgers` (Burgers parameters from a lab |E*| table)."""

from __future__ import annotations

from pavedem.cli.paths import check_output_path
from pavedem.errors import InputError

__all__ = ["register", "format_burgers", "format_invert"]


def _case_t_m(preset: str) -> tuple[float, str]:
    """t = A / L of the equal mastic balls of the built-in yi2021-dynmod case at a preset."""
    from pavedem.analysis.mesoparams import geometry_factor_m
    from pavedem.config import load_case

    radius_m = float(load_case("yi2021-dynmod", preset=preset).specimen.matrix.ball_radius_m)
    t_m = float(geometry_factor_m(radius_m))
    return t_m, f"pi r / 2 of the {preset} preset's mastic balls (r = {radius_m * 1e3:g} mm)"


def format_burgers(doc: dict) -> str:
    """The contact Burgers set and, for the built-in data, the comparison with the paper's Table 3."""
    m = doc["meso"]
    lines = [
        f"Burgers contact parameters, ageing {doc['ageing']} ({doc['source']})",
        f"t = A/L = {m['t_m']:.6g} m ({doc['t_source']}); tangential = normal / 2(1 + nu), nu = {m['poisson']:g}",
        f"{'':12}{'Kmaxwell N/m':>14}{'Cmaxwell N s/m':>16}{'Kkelvin N/m':>14}{'Ckelvin N s/m':>16}",
    ]
    for label, keys in (
        ("normal", ("km_n_m", "cm_ns_m", "kk_n_m", "ck_ns_m")),
        ("tangential", ("kms_n_m", "cms_ns_m", "kks_n_m", "cks_ns_m")),
    ):
        lines.append(f"{label:12}" + "".join(f"{m[k]:>{w}.5g}" for k, w in zip(keys, (14, 16, 14, 16))))
    comp = doc.get("paper_comparison")
    if comp:
        lines += [
            "",
            "paper's Table 3 (its converted set, same units as Table 2) against Table 2:",
            f"{'column':10}{'Table 2':>12}{'Table 3 n':>12}{'T3/T2':>8}{'rel. E1':>9}{'n/t':>7}  nearest t x Table 2",
        ]
        for r in comp:
            lines.append(
                f"{r['column']:10}{r['macro']:>12.5g}{r['paper_normal']:>12.5g}{r['paper_over_macro']:>8.4g}"
                f"{r['relative_to_e1']:>9.4g}{r['tangential_factor']:>7.4g}  {r['best_match_column'] or 'none within 1 %'}"
                f" (ratio {r['best_match_relative_to_e1']:.4g})"
            )
        lines.append("T3/T2 would be one constant t in every column under Eqs. 1-8; it is not (rel. E1 != 1),")
        lines.append(
            f"so the paper's set is not Eqs. 1-8 applied to Table 2. n/t: normal over tangential in Table 3"
            f" (2(1 + nu) = {comp[0]['expected_tangential_factor']:g})."
        )
        swapped = [r for r in comp if r["best_match_column"] not in (None, r["column"])]
        if swapped:
            lines.append(
                "columns of Table 3 nearest another Table 2 column times the E1 t: "
                + ", ".join(f"{r['column']} ~ {r['best_match_column']}" for r in swapped)
                + " (exchanged in the paper's table?)"
            )
    return "\n".join(lines)


def _burgers(args) -> int:
    from pavedem.analysis import mesoparams as mp
    from pavedem.analysis.atomic import json_dumps

    if args.macro is None and args.ageing not in mp.AGEING_STATES:
        raise InputError("--ageing", args.ageing, "one of " + ", ".join(mp.AGEING_STATES) + " (or --macro FILE)")
    macro = mp.read_burgers_macro(args.macro, args.ageing) if args.macro else mp.builtin_burgers_macro(args.ageing)
    if args.t_m is not None and args.specimen:
        raise InputError("--t-m", args.t_m, "either --t-m or --specimen, not both")
    if args.t_m is not None:
        t_m, t_source = args.t_m, "given"
    elif args.specimen:
        geo = mp.specimen_geometry_factor(args.specimen)
        t_m, t_source = geo["mean_m"], f"mean over {geo['n_contacts']} mastic contacts of {args.specimen}"
    else:
        t_m, t_source = _case_t_m(args.preset)
    meso = mp.burgers_macro_to_meso(macro, t_m, args.poisson)
    doc = {
        "ageing": args.ageing,
        "source": str(args.macro) if args.macro else "paper's Table 2",
        "macro": {c: getattr(macro, c) for c in mp.BURGERS_COLUMNS},
        "meso": meso.to_dict(),
        "t_source": t_source,
    }
    if args.macro is None:
        doc["paper_comparison"] = mp.compare_with_paper(args.ageing, args.poisson)
    print(json_dumps(doc) if args.json else format_burgers(doc))
    return 0


def format_invert(doc: dict) -> str:
    lines = [f"parallel-bond parameters from the {doc['lines']} calibration lines"]
    for name, r in doc["parameters"].items():
        ln = r["line"]
        flag = "" if r["in_range"] else f"  OUTSIDE fitted range {ln['x_min']:g}-{ln['x_max']:g} (extrapolated)"
        lines.append(
            f"{name:12} = {r['value']:.4g}   from {r['from']} = {r['given']:g}"
            f" on {ln['slope']:g} x {ln['intercept']:+g}{flag}"
        )
    return "\n".join(lines)


def _invert(args) -> int:
    from pavedem.analysis import mesoparams as mp
    from pavedem.analysis.atomic import json_dumps

    lines = mp.paper_lines() if args.lines == "paper" else mp.read_lines(args.lines)
    params = mp.invert_lines(lines, args.tensile_gpa, args.compressive_gpa, args.poisson)
    doc = {"lines": args.lines, "parameters": params}
    print(json_dumps(doc) if args.json else format_invert(doc))
    return 0


def _dynmod_table(path):
    """The lab |E*| table: the paper's Table 7, or a CSV with ageing, frequency_hz, dynamic_modulus_pa[, phase_angle_deg]."""
    import numpy as np
    import pandas as pd

    from pavedem.analysis.mesoparams import builtin_dynamic_modulus
    from pavedem.analysis.tables import read_csv_table

    if path is None:
        return builtin_dynamic_modulus(), "paper's Table 7"
    df = read_csv_table(path, "--dynmod", "a lab dynamic modulus CSV")
    need = ("ageing", "frequency_hz", "dynamic_modulus_pa")
    missing = [c for c in need if c not in df.columns]
    if missing:
        raise InputError("--dynmod", str(path), "columns " + ", ".join(need) + f" (missing {', '.join(missing)})")
    df["ageing"] = df["ageing"].astype(str)
    for col in ("frequency_hz", "dynamic_modulus_pa", "phase_angle_deg"):
        if col in df.columns:
            values = pd.to_numeric(df[col], errors="coerce").astype(float)
            bad = ~np.isfinite(values.to_numpy())  # text, an empty cell or an infinity
            if bad.any():
                row = int(bad.argmax())
                cell = df[col].iloc[row]
                cell = "" if pd.isna(cell) else cell if isinstance(cell, str) else float(cell)
                raise InputError(f"--dynmod {col}", cell, f"a finite number in row {row + 1} of {path}")
            df[col] = values
    if "phase_angle_deg" in df.columns:
        outside = ~df["phase_angle_deg"].between(0.0, 90.0)
        if outside.any():
            row = int(outside.to_numpy().argmax())
            value = float(df["phase_angle_deg"].iloc[row])
            raise InputError(
                "--dynmod phase_angle_deg", value, f"a phase angle of 0-90 degrees (row {row + 1} of {path})"
            )
    repeated = df.duplicated(["ageing", "frequency_hz"], keep="first").to_numpy()
    if repeated.any():
        row = int(repeated.argmax())
        a, f = df["ageing"].iloc[row], float(df["frequency_hz"].iloc[row])
        first = int(((df["ageing"] == a) & (df["frequency_hz"] == f)).to_numpy().argmax())
        raise InputError(
            "--dynmod frequency_hz",
            f,
            f"each frequency once per ageing state ({a}: rows {first + 1} and {row + 1} of {path})",
        )
    return df, str(path)


def _fit_burgers(args) -> int:
    from pathlib import Path

    from pavedem.analysis.atomic import json_dumps
    from pavedem.analysis.burgers import fit_burgers_to_modulus
    from pavedem.yade_scripts.runtime.files import atomic_write_text

    table, source = _dynmod_table(args.dynmod)
    if args.ageing is not None:
        states = [a.strip() for a in args.ageing.split(",")]
        if "" in states or len(set(states)) < len(states):
            raise InputError("--ageing", args.ageing, "ageing states separated by commas, each once")
    else:
        states = list(dict.fromkeys(table["ageing"]))
    for a in states:
        if not (table["ageing"] == a).any():
            raise InputError("--ageing", a, f"an ageing state of {source}: " + ", ".join(sorted(set(table["ageing"]))))
    if args.out and not Path(args.out).resolve().parent.is_dir():
        raise InputError("--out", args.out, "a file in an existing directory")
    check_output_path(args.out, "--out", "file")
    fits = {}
    for a in states:
        rows = table[table["ageing"] == a].sort_values("frequency_hz")
        phase = rows["phase_angle_deg"] if "phase_angle_deg" in rows.columns else None
        n_data = len(rows) + (0 if phase is None else int(phase.notna().sum()))
        if n_data < 4:  # four Burgers parameters: fewer data leave the fit undetermined
            raise InputError(
                "--dynmod", source, f"at least 4 values (|E*| and phase angles) for ageing {a} (it has {n_data})"
            )
        fits[a] = {
            "frequencies_hz": rows["frequency_hz"].tolist(),
            "lab_modulus_pa": rows["dynamic_modulus_pa"].tolist(),
            **fit_burgers_to_modulus(rows["frequency_hz"], rows["dynamic_modulus_pa"], phase),
        }
    if args.out:
        cols = ("e1_pa", "eta1_pa_s", "e2_pa", "eta2_pa_s")
        atomic_write_text(
            Path(args.out),
            "ageing,"
            + ",".join(cols)
            + "\n"
            + "".join(f"{a}," + ",".join(f"{f[c]:.8g}" for c in cols) + "\n" for a, f in fits.items()),
        )
    doc = {"source": source, "fits": fits, "out": args.out}
    if args.json:
        print(json_dumps(doc))
        return 0
    print(f"Burgers |E*| fitted to {source} (log least squares; E* = 1 / (1/E1 + 1/(i w eta1) + 1/(E2 + i w eta2)))")
    print(
        f"{'ageing':8}{'E1 MPa':>10}{'eta1 MPa s':>12}{'E2 MPa':>10}{'eta2 MPa s':>12}{'tau1 s':>9}{'tau2 s':>9}"
        f"{'max err':>9}"
    )
    for a, f in fits.items():
        print(
            f"{a:8}{f['e1_pa'] / 1e6:>10.5g}{f['eta1_pa_s'] / 1e6:>12.5g}{f['e2_pa'] / 1e6:>10.5g}"
            f"{f['eta2_pa_s'] / 1e6:>12.5g}{f['maxwell_s']:>9.3g}{f['kelvin_s']:>9.3g}{100 * f['max_error']:>8.2g}%"
        )
    if args.out:
        print(f"written: {args.out} (use with `pavedem reproduce yi2021-dynmod --burgers {args.out}`)")
    return 0


def register(sub) -> None:
    p = sub.add_parser(
        "mesoparams", help="meso-parameters of Yi et al. (2021): Burgers conversion and fit, line inversion"
    )
    psub = p.add_subparsers(dest="mesoparams", metavar="STEP", required=True)
    b = psub.add_parser("burgers", help="Burgers macro (nanoindentation) to contact parameters, Eqs. 1-8")
    b.add_argument("--ageing", required=True, help="none, 2d, 5d or 8d (built-in Table 2), or a row of --macro")
    b.add_argument("--macro", help="CSV with columns ageing, e1_pa, eta1_pa_s, e2_pa, eta2_pa_s (default: the paper's)")
    b.add_argument("--t-m", type=float, help="geometry factor t = A/L (m); default pi r/2 of the case's mastic balls")
    b.add_argument("--specimen", help="bodies.npz of `pavedem specimen`: t = mean A/L over its mastic contacts")
    b.add_argument(
        "--preset", default="quick", help="preset of yi2021-dynmod whose ball radius gives t (default quick)"
    )
    b.add_argument("--poisson", type=float, default=0.25, help="Poisson ratio of the tangential split (default 0.25)")
    b.add_argument("--json", action="store_true", help="print JSON")
    b.set_defaults(func=_burgers)

    i = psub.add_parser("invert", help="invert calibration lines to pb_emod, emod and stiffness ratio")
    i.add_argument("--tensile-gpa", type=float, required=True, help="lab tensile modulus (GPa)")
    i.add_argument("--compressive-gpa", type=float, required=True, help="lab compressive modulus (GPa)")
    i.add_argument("--poisson", type=float, required=True, help="target Poisson ratio (the paper: 0.35)")
    i.add_argument(
        "--lines",
        default="paper",
        help="'paper' or a CSV with columns quantity, parameter, slope, intercept, x_min, x_max",
    )
    i.add_argument("--json", action="store_true", help="print JSON")
    i.set_defaults(func=_invert)

    f = psub.add_parser(
        "fit-burgers", help="fit Burgers parameters to a lab dynamic modulus table (|E*| per frequency)"
    )
    f.add_argument(
        "--dynmod",
        help="CSV with columns ageing, frequency_hz, dynamic_modulus_pa[, phase_angle_deg] "
        "(default: the paper's Table 7)",
    )
    f.add_argument("--ageing", help="states to fit, e.g. none,2d (default every state of the table)")
    f.add_argument("--out", help="write the fitted sets as a Burgers CSV (ageing, e1_pa, eta1_pa_s, e2_pa, eta2_pa_s)")
    f.add_argument("--json", action="store_true", help="print JSON")
    f.set_defaults(func=_fit_burgers)
