"""The extension engine: a PyRunner pass every k steps over per-contact NumPy state (operator split)."""

# Engine side: standard library and numpy only.

from __future__ import annotations

import gc
import math
import time

import numpy as np

from pavedem.yade_scripts.runtime.laws import kernels as kn_
from pavedem.yade_scripts.runtime.laws.analytic import fast_time_constant
from pavedem.yade_scripts.runtime.laws.assign import LawTable, pair_name
from pavedem.yade_scripts.runtime.laws.breakage import BREAK_COLUMNS, break_row, breakage_counts
from pavedem.yade_scripts.runtime.laws.burgers_group import BurgersGroup
from pavedem.yade_scripts.runtime.laws.groups import LinearGroup, _lookup
from pavedem.yade_scripts.runtime.laws.models import BurgersModel, LinearModel, ParallelBondModel
from pavedem.yade_scripts.runtime.laws.pbond_group import PBondGroup

__all__ = ["LawExtension", "ContactBlowUpError", "DEFAULT_VISC_EPS"]

# the viscous step limit h <= visc_eps * tau_min of the adaptive pass interval; the one copy of its
# default (the cai2013 `[test]` model, pavedem.workflows.cai2013.CsrTest, reads it from here)
DEFAULT_VISC_EPS = 2e-3


def _known(ratio: float):
    """A recorded step ratio for the summary and checkpoints: None when unknown (NaN) or never measured (0)."""
    return None if ratio != ratio or ratio == 0.0 else float(ratio)


class ContactBlowUpError(RuntimeError):
    """A contact force became non-finite or exceeded the sane bound."""


class LawExtension:
    """Owns the contacts of the phase pairs in ``table`` and runs the Python half of their laws.

    Parameters
    ----------
    table : LawTable
        Models per phase pair (with the draws' ratios, rate and time scaling).
    phases : sequence of str
        Phase of each body id ("aggregate", "mortar", "wall", "sensor").
    radii_m : sequence of float
        Radius of each body id (ignored for walls).
    clumps : sequence of int, optional
        Clump id of each body (-1: none); two aggregate bodies of one clump are "interior".
    rng : numpy.random.Generator
        Seeded generator of the model and strength draws.
    k : int or None
        Fixed pass interval in steps; None = adaptive (start at ``k_start``).
    name : str
        Name under which the engine is exposed in ``__main__`` (PyRunner command) and registered.

    Adaptive k: the largest interval the accuracy allows, so that the pass costs as small a
    fraction of the stepping as it can: (i) ``h = k dt <= visc_eps * tau_min`` (tau_min the
    fast relaxation time of the stiffest Burgers contact) and (ii) for bonds near failure
    (stress ratio = stress / strength >= ``lazy_ratio``) a ratio change of at most
    ``ratio_eps`` per pass, for the others no climb to failure within ``2 full_every``
    passes, from each bond's measured ratio rate per step; k grows by at most a factor 2 per pass, shrinks at once, and
    stays within [1, ``k_max``]. The measured share of wall time spent in passes is reported.
    With an adaptive k the Burgers contacts are updated only on passes where waiting one
    more pass would make their viscous step exceed ``visc_eps * tau_min``, and parallel
    bonds far from failure (stress ratio below ``lazy_ratio``) re-read their moments only
    every ``full_every`` passes; the ratio change per pass is measured on fresh reads.

    Rotation: stored shear vectors (Kelvin displacements, the parallel bond's linear and
    bond shares) are projected onto the current contact plane every ``rotation_every``
    passes (reading a contact normal costs about 2 us).
    """

    def __init__(
        self,
        table: LawTable,
        phases,
        radii_m,
        rng,
        clumps=None,
        k=None,
        name="pavedem_laws",
        k_start=1,
        k_max=500,
        visc_eps=DEFAULT_VISC_EPS,
        ratio_eps=2e-3,
        force_bound_n=1e9,
        track_rotation=True,
        rotation_every=10,
        full_every=10,
        lazy_ratio=0.5,
        readopt="none",
    ):
        self.table = table
        self.phases = list(phases)
        # contacts that part and touch again between two passes keep their Interaction but get
        # YADE's stock physics; the pass can re-adopt them ("walls": those with a wall, the rollers
        # and platens; "all"; "none", the default for now: with "walls" or "all" the tiny dfos beam's
        # Condition II fails its reaction balance, 9-15 %, while Condition I balances better; LAWS.md)
        if readopt not in ("walls", "all", "none"):
            raise ValueError(f"readopt = {readopt!r}: expected 'walls', 'all' or 'none'")
        self.readopt = readopt
        self._is_wall = np.array([p == "wall" for p in self.phases], bool)
        self.radii = np.asarray(radii_m, float)
        self.clumps = np.asarray(clumps if clumps is not None else [-1] * len(self.phases), int)
        self.rng = rng
        self.fixed_k = k
        self.k = int(k or k_start)
        self.k_max = int(k_max)
        self.visc_eps, self.ratio_eps = float(visc_eps), float(ratio_eps)
        self.force_bound_n = float(force_bound_n)
        self.track_rotation = bool(track_rotation)
        self.rotation_every = max(1, int(rotation_every))
        self.read_normals = self.bond_read_normals = False
        self.full_every, self.lazy_ratio = max(1, int(full_every)), float(lazy_ratio)
        self.full_pass = True
        self.burgers_last_s = 0.0
        # the longest viscous step taken over the fastest Burgers time constant (asked: visc_eps; the adaptive
        # interval can reach 1.5x it when k doubles), and one DEM step over it: above visc_eps no interval can
        # meet it (a time-scaling factor far beyond the studies' divided the viscosities; the explicit Maxwell
        # update is unstable for h > 2 tau_M). NaN: not known for the whole run (resumed from an older checkpoint)
        self.viscous_step_over_tau_max = 0.0
        self.dt_over_tau_max = 0.0
        self.name = name
        self.groups = {"linear": LinearGroup(), "pbond": PBondGroup(), "burgers": BurgersGroup()}
        self.ignored: list = []  # interactions of pairs without a law (never touched)
        self.known: set = set()
        self.breaks: list = []
        self.n_bonds_initial = 0
        self.dissipated_j = 0.0
        self.n_passes = 0
        # the parallel bonds' split (its compression/tension switch, slider) every this many passes: the
        # dynamic modulus job passes more often for fast Burgers contacts, while bond passes that frequent
        # made its top force noisy (15-22 % fit residual); 1: every pass (set by the job, not a checkpoint)
        self.pbond_every = 1
        self.n_bond_passes = 0  # passes that ran the bonds' split
        self.pass_wall_s = 0.0
        self.last_time_s = 0.0
        self.k_history: list = []
        self._k_limit = math.inf  # largest k the bonds allow, from this pass
        self.iter = 0
        self.step_wall_s = 0.0
        self._runner = None
        self._tau_cache = None

    # -- set-up ---------------------------------------------------------------------------
    def attach(self, bonded=True) -> None:
        """Adopt every existing contact (with bonds if ``bonded``) and add the PyRunner."""
        from yade import O
        from yade.wrapper import PyRunner

        self._expose()
        self.last_time_s = self.burgers_last_s = float(O.time)
        inters = [i for i in O.interactions if i.isReal]
        self._adopt(inters, bonded=bonded)
        self.n_bonds_initial = int(sum(int(np.sum(g.state == kn_.INTACT)) for g in self.groups.values()))
        runner = PyRunner(command=f"{self.name}.run_pass()", iterPeriod=self.k, label=self.name + "_runner")
        engines = list(O.engines)
        pos = next(j for j, e in enumerate(engines) if type(e).__name__ == "InteractionLoop") + 1
        engines.insert(pos, runner)
        O.engines = engines
        self._runner = runner
        if any(isinstance(m, BurgersModel) and m.moments and m.moments_without_bond for m in self.table.models):
            # moments on contacts without an intact bond (cohesionBroken): YADE's moment law must
            # run for them too. Otherwise the law's default (off) stops the moments at the step a
            # contact bond breaks, and never-bonded and new contacts carry none (Cai et al. 2013)
            law = self._law()
            if law is not None:
                law.always_use_moment_law = True

    def _expose(self):
        import __main__

        setattr(__main__, self.name, self)

    @staticmethod
    def _law():
        from yade import O

        for e in O.engines:
            if type(e).__name__ == "InteractionLoop":
                for f in e.lawDispatcher.functors:
                    if type(f).__name__ == "Law2_ScGeom6D_CohFrictPhys_CohesionMoment":
                        return f
        return None

    def _pair_of(self, id1: int, id2: int) -> tuple:
        p1, p2 = self.phases[id1], self.phases[id2]
        same = self.clumps[id1] >= 0 and self.clumps[id1] == self.clumps[id2]
        wall = "wall" in (p1, p2)
        return pair_name(p1, p2, same), wall

    def _adopt(self, inters: list, bonded: bool, mid_run: bool = False) -> None:
        """Assign models to new interactions and set their physics (``mid_run``: contacts that formed
        since the last pass keep the force they have; see ``LinearGroup.init_physics``)."""
        if not inters:
            return
        ids = np.array([(i.id1, i.id2) for i in inters], dtype=np.int64)
        pairs, walls = zip(*(self._pair_of(a, b) for a, b in ids.tolist()))
        walls = np.asarray(walls)
        model_idx = self.table.draw_models(list(pairs), self.rng, bonded=bonded)
        strengths = self.table.draw_strengths(model_idx, self.rng)
        un = np.array([i.geom.penetrationDepth for i in inters])
        for key in map(tuple, ids.tolist()):
            self.known.add(key)
        for j in np.flatnonzero(model_idx < 0).tolist():
            self.ignored.append(inters[j])
        for m_idx in sorted(set(model_idx.tolist()) - {-1}):
            model = self.table.models[m_idx]
            for wall in (False, True):
                sel = np.flatnonzero((model_idx == m_idx) & (walls == wall))
                if len(sel):
                    self._adopt_model(
                        model,
                        m_idx,
                        [inters[j] for j in sel.tolist()],
                        ids[sel],
                        wall,
                        {k: v[sel] for k, v in strengths.items()},
                        un[sel],
                        keep_force=mid_run,
                    )

    def _radii(self, ids, wall):
        r = self.radii[ids]
        if wall:  # the ball's radius first
            ball_first = np.array([self.phases[a] != "wall" for a in ids[:, 0]])
            r1 = np.where(ball_first, r[:, 0], r[:, 1])
            return r1, r1
        return r[:, 0], r[:, 1]

    def _adopt_model(self, model, m_idx, inters, ids, wall, strengths, un, keep_force=False):
        r1, r2 = self._radii(ids, wall)
        n = len(inters)
        base = {"id1": ids[:, 0], "id2": ids[:, 1], "model": np.full(n, m_idx), "state": np.zeros(n)}
        if isinstance(model, ParallelBondModel):
            bondable = strengths["tensile_pa"] > 0
            if np.any(~bondable):  # a non-positive strength draw: no bond, linear contact
                nb = np.flatnonzero(~bondable)
                lin = LinearModel(
                    emod_pa=model.emod_pa,
                    kratio=model.kratio,
                    kn_n_m=model.kn_n_m,
                    ks_n_m=model.ks_n_m,
                    friction=model.friction,
                )
                self._adopt_model(
                    lin,
                    m_idx,
                    [inters[j] for j in nb.tolist()],
                    ids[nb],
                    wall,
                    {k: v[nb] for k, v in strengths.items()},
                    un[nb],
                    keep_force,
                )
                keep = np.flatnonzero(bondable)
                if len(keep) == 0:
                    return
                inters, ids, r1, r2, un = [inters[j] for j in keep.tolist()], ids[keep], r1[keep], r2[keep], un[keep]
                strengths = {k: v[keep] for k, v in strengths.items()}
                n = len(keep)
                base = {"id1": ids[:, 0], "id2": ids[:, 1], "model": np.full(n, m_idx), "state": np.zeros(n)}
            group = self.groups["pbond"]
            vals = dict(base, **PBondGroup.values(model, r1, r2, wall, strengths, un))
            vals["state"] = np.full(n, kn_.INTACT)
            start = len(group)
            group.append(inters, vals)
            group.init_physics(slice(start, None))
        elif isinstance(model, BurgersModel):
            group = self.groups["burgers"]
            vals = dict(base, **BurgersGroup.values(model, r1, r2, wall, strengths, un))
            start = len(group)
            group.append(inters, vals)
            group.init_physics(
                slice(start, None), strengths["normal_n"], strengths["shear_n"], np.full(n, model.friction)
            )
        else:
            group = self.groups["linear"]
            vals = dict(base, **LinearGroup.values(model, r1, r2, wall))
            vals["state"] = np.full(n, kn_.NEVER_BONDED)
            start = len(group)
            group.append(inters, vals)
            group.init_physics(slice(start, None), keep_force=keep_force)

    # -- the pass -------------------------------------------------------------------------
    def run_pass(self) -> None:
        """What the PyRunner calls every k steps: bookkeeping, viscous update, bond criterion, k.

        Python's cyclic garbage collector is paused for the pass: a pass builds about a hundred
        thousand short-lived lists and tuples (one per contact and vector), which set off dozens of
        collections over every tracked object of the scene's wrappers; none of them is a cycle.
        Measured on the cai2013 paper specimen at 5e-5 1/s (17,300 contacts, 61 passes, twice):
        135-136 against 106-112 ms of CPU a pass. The values are the same; collection resumes
        after the pass.
        """
        was_enabled = gc.isenabled()
        if was_enabled:
            gc.disable()
        try:
            self._run_pass()
        finally:
            if was_enabled:
                gc.enable()

    def _run_pass(self) -> None:
        from yade import O

        t0 = time.perf_counter()
        now = float(O.time)
        h_s = now - self.last_time_s
        self.iter = int(O.iter)
        self._k_limit = math.inf
        if self.pbond_every > 1 and self.fixed_k is None:
            raise ValueError("pbond_every > 1 needs a fixed pass interval k (the bond limits of k count every pass)")
        # the bonds' cadences count their own passes (every pass when pbond_every = 1)
        bond_pass = self.n_passes % self.pbond_every == 0
        bond_count = self.n_passes // self.pbond_every
        # stored vectors follow the contact's rotation every ``rotation_every`` passes (Burgers) and bond passes
        self.read_normals = self.track_rotation and self.n_passes % self.rotation_every == 0
        self.bond_read_normals = self.track_rotation and bond_pass and bond_count % self.rotation_every == 0
        self.full_pass = bond_count < 2 or bond_count % self.full_every == 0
        self._drop_dead()
        self._adopt_new()
        if h_s > 0 and bond_pass:
            self.groups["pbond"].update(h_s, self)  # (h_s is not used by the bond update)
            self.n_bond_passes += 1
        if h_s > 0:
            # Burgers: every pass at a fixed k; adaptive: only when the next pass would take the
            # viscous step beyond visc_eps tau_min
            h_b = now - self.burgers_last_s
            due = self.fixed_k is not None or h_b + self.k * O.dt > self.visc_eps * self.tau_min_s()
            if h_b > 0 and due:
                self.groups["burgers"].update(h_b, self)
                self.burgers_last_s = now
                tau = self.tau_min_s()
                self.viscous_step_over_tau_max = max(self.viscous_step_over_tau_max, h_b / tau)  # NaN stays
                self.dt_over_tau_max = max(self.dt_over_tau_max, O.dt / tau)
        self.last_time_s = now
        self.n_passes += 1
        self.pass_wall_s += time.perf_counter() - t0
        self._adapt_k()

    def _drop_dead(self) -> None:
        for group in self.groups.values():
            if not len(group):
                continue
            alive = group.alive(self._remake_counts(group))
            if np.all(alive):
                continue
            dead = np.flatnonzero(~alive)
            for i in dead.tolist():
                if group.state[i] == kn_.INTACT:
                    # YADE's fragile adhesion tripped: in shear it set cohesionBroken first and
                    # the contact died in tension later; otherwise the normal adhesion tripped
                    phys = group.phys[i]
                    code = kn_.FAILED_SHEAR if phys is not None and phys.cohesionBroken else kn_.FAILED_TENSION
                    group.state[i] = code
                    self.record_break(group, i, code)
                self.known.discard((int(group.id1[i]), int(group.id2[i])))
            group.keep(alive)
        if self.ignored:
            keep = []
            for i in self.ignored:
                if i.isReal:
                    keep.append(i)
                else:
                    self.known.discard((i.id1, i.id2))
            self.ignored = keep

    def _remake_counts(self, group):
        """Which of ``group``'s contacts count as gone when YADE re-made them (see ``readopt``)."""
        if self.readopt == "all":
            return None
        if self.readopt == "none" or not len(group):
            return np.zeros(len(group), bool)
        return self._is_wall[group.id1] | self._is_wall[group.id2]

    def _adopt_new(self) -> None:
        from yade import O

        n_real = O.interactions.countReal()
        if n_real == len(self.known):
            return
        new = [i for i in O.interactions if i.isReal and (i.id1, i.id2) not in self.known]
        # keeping the force at adoption goes with re-adoption (its force jump rang the beam); with
        # readopt "none" new contacts are adopted as before, at the model's stiffness
        self._adopt(new, bonded=False, mid_run=self.readopt != "none")

    # -- services for the groups ----------------------------------------------------------
    def note_k_limit(self, k: float) -> None:
        """A group's largest admissible pass interval (steps) for this pass."""
        self._k_limit = min(self._k_limit, k)

    def record_break(self, group, i: int, code: int) -> None:
        """Log the failure of ``group``'s contact ``i`` (mode ``code``) where and when it happened."""
        from yade import O

        a, b = int(group.id1[i]), int(group.id2[i])
        self.breaks.append(
            break_row(
                O.time,
                O.iter,
                a,
                b,
                code,
                group.kind,
                O.bodies[a].state.pos,
                O.bodies[b].state.pos,
                self.phases[a] == "wall",
                self.phases[b] == "wall",
            )  # fmt: skip
        )

    def guard(self, group, idx: np.ndarray, fn: np.ndarray, fs: np.ndarray) -> None:
        """Stop the run naming the contact when a force is not finite or beyond the bound."""
        mag = np.abs(fn) + np.sqrt(np.sum(fs * fs, axis=1))
        bad = np.flatnonzero(~np.isfinite(mag) | (mag > self.force_bound_n))
        if len(bad) == 0:
            return
        from pavedem.yade_scripts.runtime.progress import emit

        rows = [
            {
                "id1": int(group.id1[idx[j]]),
                "id2": int(group.id2[idx[j]]),
                "model": group.kind,
                "normal_force_n": float(fn[j]),
                "shear_force_n": fs[j].tolist(),
            }
            for j in bad[:10].tolist()
        ]
        msg = (
            f"contact force out of bounds (|F| > {self.force_bound_n:g} N or not finite) in "
            f"{len(bad)} {group.kind} contacts, first: {rows[0]}"
        )
        emit("error", reason="contact_guard", message=msg, contacts=rows)
        raise ContactBlowUpError(msg)

    # -- adaptive pass interval -----------------------------------------------------------
    def tau_min_s(self) -> float:
        """Shortest Burgers time constant among owned contacts (inf without Burgers).

        The fast root of the Burgers relaxation, ``1/r2 = 2 p2 / (p1 + sqrt(p1^2 - 4 p2))``
        (see :func:`analytic.relaxation_stiffness`), in the normal and shear directions
        (moments share them: their four parameters are scaled alike).
        """
        g = self.groups["burgers"]
        if not len(g):
            return math.inf
        # the group's arrays are new objects after any append or compaction: the cache holds the one it saw
        if self._tau_cache is not None and self._tau_cache[0] is g.km:
            return self._tau_cache[1]
        tau = float(
            min(
                np.min(fast_time_constant(g.km, g.cm, g.kk, g.ck)),
                np.min(fast_time_constant(g.kms, g.cms, g.kks, g.cks)),
            )
        )
        self._tau_cache = (g.km, tau)
        return tau

    def _adapt_k(self) -> None:
        from yade import O

        if self.fixed_k is None:
            k_acc = self.visc_eps * self.tau_min_s() / O.dt if O.dt > 0 else math.inf
            k_acc = min(k_acc, self._k_limit)
            new_k = int(max(1, min(2 * self.k, math.floor(min(k_acc, float(self.k_max))))))
            if new_k != self.k:
                self.k = new_k
                if self._runner is not None:
                    self._runner.iterPeriod = new_k
        self.k_history.append(self.k)

    # -- results --------------------------------------------------------------------------
    def breakage_counts(self) -> dict:
        """Numbers of bond failures by mode, and as percentages of the initial bonds."""
        return breakage_counts(self.breaks, self.n_bonds_initial)

    def write_breakage(self, ctx, name: str = "bond_breakage.csv") -> None:
        """Write every bond failure (time, ids, mode 2 = tension / 3 = shear, model, place) as CSV."""
        ctx.write_csv(name, BREAK_COLUMNS, self.breaks)

    def summary(self) -> dict:
        return {
            "k": self.k,
            "k_mean": float(np.mean(self.k_history)) if self.k_history else float(self.k),
            "n_passes": self.n_passes,
            "n_bond_passes": self.n_bond_passes,
            "pbond_every": self.pbond_every,
            "pass_wall_s": self.pass_wall_s,
            "contacts": {k: len(g) for k, g in self.groups.items()},
            "ignored": len(self.ignored),
            "viscous_work_j": self.dissipated_j,
            "breakage": self.breakage_counts(),
            # None when no Burgers contact was ever updated; above visc_eps: viscous steps coarser than asked
            "visc_eps": self.visc_eps,
            "viscous_step_over_tau_max": _known(self.viscous_step_over_tau_max),
            "dt_over_tau_max": _known(self.dt_over_tau_max),
        }

    # -- checkpoints ----------------------------------------------------------------------
    def get_state(self) -> dict:
        return {
            "groups": {k: g.get_state() for k, g in self.groups.items()},
            "ignored": [(i.id1, i.id2) for i in self.ignored],
            "breaks": [list(b) for b in self.breaks],
            "scalars": {
                "k": self.k,
                "n_bonds_initial": self.n_bonds_initial,
                "dissipated_j": self.dissipated_j,
                "n_passes": self.n_passes,
                "n_bond_passes": self.n_bond_passes,
                "last_time_s": self.last_time_s,
                "burgers_last_s": self.burgers_last_s,
                # 0.0: none measured yet; None (NaN here): unknown since an older checkpoint
                "viscous_step_over_tau_max": None
                if math.isnan(self.viscous_step_over_tau_max)
                else self.viscous_step_over_tau_max,
                "dt_over_tau_max": None if math.isnan(self.dt_over_tau_max) else self.dt_over_tau_max,
            },
            "k_history": list(self.k_history),
            "rng": self.rng.bit_generator.state,
        }

    def set_state(self, st: dict) -> None:
        """Restore after the scene was loaded: arrays back, YADE wrappers re-bound by ids."""
        from yade import O

        for k, g in self.groups.items():
            g.set_state(st["groups"][k], O.interactions)
        self.ignored = [_lookup(O.interactions, int(a), int(b)) for a, b in st["ignored"]]
        self.ignored = [i for i in self.ignored if i is not None]
        self.known = {(int(a), int(b)) for g in self.groups.values() for a, b in zip(g.id1, g.id2)}
        self.known |= {(i.id1, i.id2) for i in self.ignored}
        self.breaks = [list(b) for b in st["breaks"]]
        sc = st["scalars"]
        self.k, self.n_bonds_initial = int(sc["k"]), int(sc["n_bonds_initial"])
        self.dissipated_j, self.n_passes, self.last_time_s = sc["dissipated_j"], sc["n_passes"], sc["last_time_s"]
        self.n_bond_passes = sc.get("n_bond_passes", self.n_passes)  # before 2026-12-25 every pass was one
        self.burgers_last_s = sc["burgers_last_s"]
        for key in ("viscous_step_over_tau_max", "dt_over_tau_max"):  # None: not recorded (older checkpoint)
            setattr(self, key, math.nan if sc.get(key) is None else float(sc[key]))
        self.k_history = list(st["k_history"])
        self.rng.bit_generator.state = st["rng"]
        self._expose()
        self._runner = next((e for e in O.engines if getattr(e, "label", "") == self.name + "_runner"), None)
