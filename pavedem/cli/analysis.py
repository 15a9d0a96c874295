"""`pavedem design` (orthogonal arrays, factorials, run lists) and `pavedem analyze` (ANOVA, ranges)."""

from __future__ import annotations

import csv
import io
import json
import sys
from pathlib import Path

from pavedem.cli.paths import check_output_path
from pavedem.errors import InputError
from pavedem.yade_scripts.runtime.files import json_dumps

__all__ = ["register"]

BUILTIN_TABLES = {"dfos-table9": ("dfos_table9.csv", "coefficient")}


def _parse_columns(text: str | None) -> list[int] | None:
    if text is None:
        return None
    try:
        return [int(c) for c in text.split(",")]
    except ValueError as exc:
        raise InputError("--columns", text, "comma-separated column numbers, e.g. 1,2,4") from exc


def design_to_csv(design) -> str:
    """The runs of a design as CSV text (``run`` then one column per factor)."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=["run", *design.factors], lineterminator="\n")
    writer.writeheader()
    writer.writerows(design.to_records())
    return buf.getvalue()


def design_to_text(design) -> str:
    """The runs of a design as an aligned table with a header line."""
    cols = ["run", *design.factors]
    records = design.to_records()
    cells = [[str(r[c]) if not isinstance(r[c], float) else f"{r[c]:g}" for c in cols] for r in records]
    widths = [max(len(c), *(len(row[i]) for row in cells)) for i, c in enumerate(cols)]
    head = f"{design.name}: {len(records)} runs, factors " + ", ".join(
        f"{f} ({len(v)} levels{', column ' + str(c) if design.columns else ''})"
        for f, v, c in zip(design.factors, design.factors.values(), design.columns or [None] * len(design.factors))
    )
    lines = [head, "  ".join(c.rjust(w) for c, w in zip(cols, widths))]
    lines += ["  ".join(v.rjust(w) for v, w in zip(row, widths)) for row in cells]
    return "\n".join(lines)


def _design(args) -> int:
    from pavedem.analysis.atomic import atomic_write_text
    from pavedem.analysis.designs import ARRAYS, BUILTIN_RUN_LISTS, make_design, parse_factor_spec

    if args.list:
        print("orthogonal arrays: " + ", ".join(ARRAYS) + " (short names like L16 resolve by level count)")
        print("also: full (full factorial of --factors); built-in run lists: " + ", ".join(BUILTIN_RUN_LISTS))
        return 0
    if not args.name:
        raise InputError("design", None, "an array name (e.g. L16), 'full' or a built-in run list (see --list)")
    check_output_path(args.out, "--out", "file")
    factors = {}
    for spec in args.factors or []:
        name, levels = parse_factor_spec(spec)
        if name in factors:
            raise InputError("factor", name, "each factor given once")
        factors[name] = levels
    design = make_design(args.name, factors, _parse_columns(args.columns))
    if args.json:
        text = json_dumps(design.to_json_dict(), indent=2)
    elif args.csv:
        text = design_to_csv(design)
    else:
        text = design_to_text(design)
    if args.out:
        atomic_write_text(args.out, text if text.endswith("\n") else text + "\n")
        # under --json stdout carries JSON or nothing: the note goes to stderr
        print(f"wrote {args.out} ({len(design.runs)} runs)", file=sys.stderr if args.json else sys.stdout)
    else:
        print(text)
    return 0


def _analyze(args) -> int:
    from pavedem.analysis.orthogonal import analyze_orthogonal, format_analysis, read_table, write_analysis
    from pavedem.analysis.tables import builtin_table

    if (args.file is None) == (args.builtin is None):
        raise InputError("FILE", args.file, "a CSV file or --builtin NAME (exactly one)")
    check_output_path(args.out, "--out", "dir")
    if args.builtin is not None:
        filename, default_response = BUILTIN_TABLES[args.builtin]
        df = builtin_table(filename)
        response = args.response or default_response
    else:
        df = read_table(args.file)  # a missing or unreadable file first: it is the first thing named
        if not args.response:
            raise InputError("--response", None, "the column holding the result of each run")
        response = args.response
    factors = [f.strip() for f in args.factors.split(",")] if args.factors else None
    if factors is None and args.file is not None:
        factors = _batch_factors(Path(args.file))
    result = analyze_orthogonal(df, response, factors)
    if args.json:
        print(json_dumps(result.to_json_dict()))
    else:
        print(format_analysis(result))
    if args.out:
        paths = write_analysis(result, Path(args.out))
        if not args.json:
            print("wrote " + ", ".join(str(p) for p in paths.values()))
    return 0


def _batch_factors(table: Path) -> list | None:
    """The design factors of a batch results table, from the ``batch.json`` written beside it."""
    meta = table.with_name("batch.json")
    try:
        factors = json.loads(meta.read_text()).get("factors")
    except (OSError, ValueError, AttributeError):
        return None
    if factors:
        print(f"factors from {meta}: {', '.join(factors)}", file=sys.stderr)
    return factors or None


def register(sub) -> None:
    p = sub.add_parser("design", help="print an orthogonal array, full factorial or built-in run list")
    p.add_argument("name", nargs="?", help="L4, L8, L9, L16, L16(2^15), L27, ..., 'full' or 'dfos-table9'")
    p.add_argument(
        "--factors",
        nargs="+",
        metavar="NAME=L1,L2,..",
        help="factors and their level values, e.g. modulus_pa=3e8,1.2e9,2.1e9,3e9",
    )
    p.add_argument("--columns", help="array column of each factor, e.g. 1,2,4 (default 1,2,3,..)")
    fmt = p.add_mutually_exclusive_group()
    fmt.add_argument("--json", action="store_true", help="print JSON")
    fmt.add_argument("--csv", action="store_true", help="print CSV (run, factors...)")
    p.add_argument("--out", help="write to this file (atomically) instead of printing")
    p.add_argument("--list", action="store_true", help="list the available arrays and run lists")
    p.set_defaults(func=_design)

    a = sub.add_parser("analyze", help="analyse a designed experiment")
    asub = a.add_subparsers(dest="analysis", metavar="ANALYSIS", required=True)
    o = asub.add_parser("orthogonal", help="ANOVA and range analysis of an orthogonal experiment table")
    o.add_argument("file", nargs="?", help="CSV table: factor columns and a response column")
    o.add_argument("--builtin", choices=sorted(BUILTIN_TABLES), help="analyse a dataset shipped with pavedem")
    o.add_argument("--response", help="the response column (e.g. coefficient)")
    o.add_argument(
        "--factors",
        help="factor columns, comma-separated (default: the design factors of a batch table, "
        "else every column but the response, bookkeeping and all-distinct columns)",
    )
    o.add_argument("--json", action="store_true", help="print JSON instead of tables")
    o.add_argument(
        "--out", help="directory for anova.csv, range_levels.csv, ranges.csv, analysis.json, main_effects.png"
    )
    o.set_defaults(func=_analyze)
