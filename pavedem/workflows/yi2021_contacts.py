"""yi2021-dynmod's contact parameters per ageing state: the paper's tables, a user's Burgers set, the check.

The mastic Burgers set (Table 3, or a user's macro Burgers through Eqs. 1-8), the parallel bonds from
the paper's calibration lines inverted with Table 4 and Table 6's strengths, and the closed-form check
of how far a Burgers set can make the modulus rise over the frequency band. Used by
:mod:`pavedem.workflows.yi2021`.
"""

from __future__ import annotations

import copy
import math

__all__ = [
    "TARGET_POISSON",
    "TANGENTIAL_POISSON",
    "burgers_set",
    "read_burgers_file",
    "case_burgers_set",
    "ageing_contacts",
    "burgers_check",
    "fastest_burgers_time_s",
    "passes_per_cycle",
]

# the mastic Poisson ratio of the paper's kratio line, and nu of Eqs. 5-8 for a user's Burgers set
TARGET_POISSON = 0.35
TANGENTIAL_POISSON = 0.25


def burgers_set(
    ageing: str,
    macro=None,
    poisson: float = TANGENTIAL_POISSON,
    label: str = "macro set",
) -> dict:
    """The mastic's Burgers set (Pa, Pa s; multiplied per contact by t = A/L): normal and tangential.

    Without ``macro`` the paper's Table 3 as printed; with a ``BurgersMacro`` (the user's own
    data), Eqs. 1-8: the normal values are the macro ones (times t in the engine), the
    tangential ones the normal over ``2 (1 + poisson)``; ``label`` names it in the source.
    """
    from pavedem.analysis import mesoparams as mp

    if macro is None:
        paper = mp.builtin_paper_meso(ageing)
        return {
            "normal": [float(v) for v in paper["normal"]],
            "tangential": [float(v) for v in paper["tangential"]],
            "source": "paper's Table 3",
        }
    normal = macro.values()
    return {
        "normal": normal.tolist(),
        "tangential": mp.tangential_from_normal(normal, poisson).tolist(),
        "source": f"user's {label} through Eqs. 1-8",
    }


def read_burgers_file(path, ageing_states) -> dict:
    """A user's Burgers CSV (ageing, e1_pa, eta1_pa_s, e2_pa, eta2_pa_s) as {ageing: [E1, eta1, E2, eta2]} (Pa, Pa s).

    One row without an ``ageing`` column serves every state; InputError naming ``--burgers`` otherwise.
    """
    from pavedem.analysis.mesoparams import read_burgers_macro

    return {a: read_burgers_macro(path, a, "--burgers").values().tolist() for a in ageing_states}


def case_burgers_set(contacts_job: dict) -> dict | None:
    """The Burgers set of the case's mastic-mastic ``burgers`` entry as written (None without one)."""
    m = next(
        (e["model"] for e in contacts_job["pairs"].get("mortar-mortar", []) if e["model"]["kind"] == "burgers"), None
    )
    if m is None:
        return None
    return {
        "normal": [float(m[k]) for k in ("km_n_m", "cm_ns_m", "kk_n_m", "ck_ns_m")],
        "tangential": [float(m[k]) for k in ("kms_n_m", "cms_ns_m", "kks_n_m", "cks_ns_m")],
        "source": "the case's [contacts]",
    }


def ageing_contacts(
    contacts_job: dict,
    ageing: str,
    target_poisson: float = TARGET_POISSON,
    burgers: dict | None = None,
    burgers_share: float | None = None,
    paper_tables: bool = True,
) -> dict:
    """The case's contact parameters with one ageing state's values from the paper's tables.

    Mastic Burgers (every ``burgers`` entry of a mortar pair): ``burgers`` (see ``burgers_set``;
    default the paper's Table 3), read as moduli times t = A/L per contact (``modulus_form``).
    Parallel bonds: ``emod`` and ``bond_emod`` by inverting the paper's lines with Table 4's
    compressive and tensile moduli, ``kratio`` from the Poisson line at ``target_poisson``,
    strengths from Table 6. ``paper_tables=False`` keeps the case's bonds (and its Burgers
    unless ``burgers`` is given). ``burgers_share`` replaces the mastic-mastic draw ratios by
    ``share : 1 - share`` (Burgers : parallel bond).
    """
    out = copy.deepcopy(contacts_job)
    if paper_tables:
        _set_burgers(out, burgers or burgers_set(ageing))
        _set_paper_bonds(out, ageing, target_poisson)
    elif burgers is not None:
        _set_burgers(out, burgers)
    if burgers_share is not None:
        entries = out["pairs"]["mortar-mortar"]
        for e in entries:
            e["ratio"] = burgers_share if e["model"]["kind"] == "burgers" else 1.0 - burgers_share
        out["pairs"]["mortar-mortar"] = [e for e in entries if e["ratio"] > 0]  # the engine wants positive parts
    return out


def _models(out: dict, kind: str, mastic_only: bool = True):
    """The model dicts of ``kind`` in ``out`` (only pairs with the mastic when ``mastic_only``)."""
    return [
        e["model"]
        for pair, entries in out["pairs"].items()
        if "mortar" in pair or not mastic_only
        for e in entries
        if e["model"]["kind"] == kind
    ]


def _set_burgers(out: dict, burgers: dict) -> None:
    """Every mastic Burgers entry to ``burgers`` (moduli times t = A/L per contact, ``modulus_form``)."""
    n, t = burgers["normal"], burgers["tangential"]
    for m in _models(out, "burgers"):
        m.update(
            modulus_form=True,
            km_n_m=n[0],
            cm_ns_m=n[1],
            kk_n_m=n[2],
            ck_ns_m=n[3],
            kms_n_m=t[0],
            cms_ns_m=t[1],
            kks_n_m=t[2],
            cks_ns_m=t[3],
        )


def _set_paper_bonds(out: dict, ageing: str, target_poisson: float) -> None:
    """Every parallel bond from the paper's lines inverted with Table 4, strengths from Table 6."""
    from pavedem.analysis import mesoparams as mp

    lab = mp.builtin_lab_moduli().set_index("ageing").loc[ageing]
    strength = mp.builtin_bond_strengths().set_index("ageing").loc[ageing]
    inv = mp.invert_lines(
        mp.paper_lines(), lab["tensile_modulus_pa"] / 1e9, lab["compressive_modulus_pa"] / 1e9, target_poisson
    )
    for m in _models(out, "pbond", mastic_only=False):
        m.update(
            emod_pa=inv["emod_gpa"]["value"] * 1e9,
            bond_emod_pa=inv["pb_emod_gpa"]["value"] * 1e9,
            kratio=inv["kratio"]["value"],
            bond_kratio=inv["kratio"]["value"],
            tensile_pa={"kind": "constant", "value": float(strength["tensile_strength_pa"])},
            cohesion_pa={"kind": "constant", "value": float(strength["shear_strength_pa"])},
        )


def burgers_check(test, sets: dict, contacts: dict) -> dict:
    """Per ageing state: the Burgers set used and how much its own closed form can rise over the band.

    ``contact_rise_ratio`` is ``|E*(f_max)| / |E*(f_min)|`` of the normal Burgers element
    (``pavedem.analysis.burgers``): no mixture whose only rate dependence is these contacts
    rises more. ``bond_over_burgers`` compares the mastic parallel bonds' moduli (``emod +
    bond_emod`` of mastic-mastic, else mastic-aggregate bonds; the same t = A/L) with the Burgers |E*| at the highest frequency: the larger
    it is, the less of the load the Burgers contacts carry. ``contacts``: the job contacts per state.
    """
    from pavedem.analysis.burgers import frequency_rise

    out = {}
    for a, b in sets.items():
        rise = frequency_rise(test.frequencies_hz, *b["normal"])
        mastic = {"pairs": {"mortar-mortar": contacts[a]["pairs"].get("mortar-mortar", [])}}
        pb = next(iter(_models(mastic, "pbond") + _models(contacts[a], "pbond")), None)
        bond_pa = (pb["emod_pa"] + pb["bond_emod_pa"]) if pb else None
        out[a] = {
            "source": b["source"],
            "normal_pa": b["normal"],
            "tangential_pa": b["tangential"],
            "contact_rise_ratio": rise["rise_ratio"],
            "contact_modulus_pa": rise["modulus_pa"],
            "frequencies_hz": rise["frequencies_hz"],
            "maxwell_time_s": rise["maxwell_s"],
            "kelvin_time_s": rise["kelvin_s"],
            "bond_over_burgers": bond_pa / rise["modulus_pa"][-1] if bond_pa else None,
            "burgers_share": test.burgers_share,
        }
    return out


def fastest_burgers_time_s(contacts: dict) -> float | None:
    """The shortest relaxation time (lab time, s) of the Burgers contacts in job ``contacts``; None without.

    The fast root of each element (normal and tangential), :func:`~pavedem.yade_scripts.runtime.laws.analytic.
    fast_time_constant`; the contacts' own ``time_scale`` divides the viscosities, so it divides the time too.
    """
    from pavedem.yade_scripts.runtime.laws.analytic import fast_time_constant

    normal = ("km_n_m", "cm_ns_m", "kk_n_m", "ck_ns_m")
    tangential = ("kms_n_m", "cms_ns_m", "kks_n_m", "cks_ns_m")
    taus = []
    for entries in contacts["pairs"].values():
        for m in (e["model"] for e in entries if e["model"]["kind"] == "burgers"):
            values = [float(m.get(k) or 0.0) for k in normal]
            if not all(v > 0 for v in values):
                continue
            taus.append(float(fast_time_constant(*values)))
            # a tangential value left out is the normal one over ns_ratio, as the engine fills it
            # (runtime/laws/models.py): the ratio leaves the time constant alone
            ratio = float(m.get("ns_ratio") or 1.0)
            shear = [float(m.get(k) or v / ratio) for k, v in zip(tangential, values)]
            if all(v > 0 for v in shear):
                taus.append(float(fast_time_constant(*shear)))
    return min(taus) / float(contacts.get("time_scale", 1.0)) if taus else None


def passes_per_cycle(test, contacts: dict, frequency_hz: float) -> float | None:
    """Contact-law passes per cycle at ``frequency_hz``: ``test.law_passes_per_cycle``, or more where the
    Burgers contacts relax faster than a pass: ``1 / (f * viscous_step_max * tau_fast)`` (lab time).

    The pass updates the viscous displacements once per interval h, first-order accurate in h / tau_fast:
    a lab-fitted mastic (tau_fast 12.5 ms) at 1 Hz and 20 passes a cycle (h / tau = 4) gave a single element
    |E*| 29 % below its closed form, 6 % at 5 Hz; h / tau <= 0.15 keeps it within about 1 % (the element
    under the pass scheme against its closed form, ``tests/test_yi2021_passes.py``). None: the job's
    adaptive interval (``law_passes_per_cycle = None``).
    """
    base = test.law_passes_per_cycle
    if base is None or test.law_pass_interval is not None or test.viscous_step_max is None:
        return base  # the adaptive interval, a fixed one in steps (the job then ignores the passes), or off
    tau = fastest_burgers_time_s(contacts)
    if tau is None:
        return base
    return float(max(base, math.ceil(1.0 / (frequency_hz * test.viscous_step_max * tau))))
