"""The calibration search: optuna trials in a journal file, TPE exploration, then a least-squares polish.

Why this optimiser. The budget is 20-30 DEM runs of minutes to hours each, two at a time.
- scikit-optimize's Gaussian-process minimiser suits such budgets, but the project is archived
  (no release since 2022, broken against current NumPy/scikit-learn), and it keeps its state in
  memory: resuming means pickling the optimiser.
- optuna is maintained, its ask/tell interface lets a batch of runs go out at once, and its
  journal storage (an append-only file) keeps every trial as it finishes, so a killed
  calibration resumes from its finished trials with nothing of ours to save. Its TPE sampler
  explores well but converges slowly: on a two-parameter Burgers |E*|/phase problem TPE got
  within 5 % of both parameters in 0 of 10 seeded runs at 20 trials and 3 of 10 at 30
  (the GP sampler needs PyTorch, too heavy a dependency for this).
- The objective is a weighted sum of squared relative errors, i.e. a least-squares problem
  whose residuals we have point by point. So after a short TPE exploration the search polishes
  the best point with SciPy's trust-region least squares (``least_squares``, method ``trf``,
  bounds): its finite-difference Jacobian is one batch of k runs in parallel. On the same
  problem that reaches 1e-5 in 18-21 runs from every start. Every run of both phases is an
  optuna trial; the polish is deterministic given the stored results, so a rerun replays it
  from the journal and only evaluates what is new.
"""

from __future__ import annotations

import contextlib
import math
import time
from dataclasses import dataclass, field

import numpy as np

from pavedem.calibration.space import from_unit
from pavedem.calibration.targets import objective_parts, residuals

__all__ = [
    "Search",
    "BudgetExhausted",
    "TargetReached",
    "open_study",
    "polish_start",
    "local_sensitivity",
    "FD_STEP",
    "STUDY_FD_STEP",
]

FD_STEP = 0.03  # forward-difference step of the polish, in unit coordinates (3 % of each range)
# A study whose DEM result is chaotic in its inputs (each run reproducible, but a hair's change of an
# input moves it by a few per cent) needs a step whose effect stands above that scatter.
# cai2013-csr (quick; trials of docs/results/calibrate-fit-cai2013-quick): two runs with the same
# strengths at 0.005 1/s but for a 0.03 N shift of the mean (trials 2 and 6) peaked 3.4 % apart, and a
# 3 % step of the mean strength (2.7 N) moved that peak +1.0 % where the slope measured later
# (0.10 MPa/N) gives about +5 %: the polish's first steps went the wrong way. A 10 % step (9 N)
# moved it +10 to +16 % (trials 11, 14, 17, 20) and the polish converged.
STUDY_FD_STEP = {"cai2013-csr": 0.1}
PENALTY = 10.0  # residual of a failed run (a relative error of 1000 %)


class BudgetExhausted(Exception):
    """The evaluation budget is spent."""


class TargetReached(Exception):
    """A finished trial meets the stopping tolerance at every target point (``Search.stop_within``)."""


def open_study(path, seed: int = 0):
    """The optuna study kept in the journal file ``path`` (created, or loaded to resume)."""
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = JournalStorage(JournalFileBackend(str(path)))
    probe = optuna.load_study if _exists(storage) else None
    n_old = len(probe(study_name="calibration", storage=storage).trials) if probe else 0
    sampler = optuna.samplers.TPESampler(seed=seed + n_old, multivariate=True, constant_liar=True, n_startup_trials=3)
    return optuna.create_study(
        study_name="calibration", storage=storage, sampler=sampler, direction="minimize", load_if_exists=True
    )


def _exists(storage) -> bool:
    return any(s.study_name == "calibration" for s in storage.get_all_studies())


def _key(u) -> tuple:
    return tuple(round(float(x), 9) for x in u)


@dataclass
class Search:
    """Ask, run and tell calibration trials.

    ``run_points(named)`` runs ``[(name, values), ...]`` as one batch and returns each run's
    record (``status``, ``summary`` with ``simulated``); ``budget`` caps the trials in the study;
    ``stop_within`` (a fraction, optional) ends the search at the first finished trial whose every
    weighted point is within it of the lab value, ``|s - t| <= stop_within |t|`` (stored trials
    count: a rerun of a calibration that met it runs nothing).
    """

    study: object
    params: tuple
    target: object
    objective: str
    run_points: object
    budget: int
    log: object = print
    new_runs: int = 0
    cache: dict = field(default_factory=dict)
    stop_within: float | None = None
    reached: int | None = None  # number of the first trial within stop_within
    fd_step: float = FD_STEP  # the polish's forward-difference step, a fraction of each parameter's range

    def __post_init__(self):
        for t in self.study.trials:
            if t.state.name in ("COMPLETE", "FAIL") and "u" in t.user_attrs:
                self.cache[_key(t.user_attrs["u"])] = np.array(t.user_attrs["residuals"], float)
            if t.state.name == "COMPLETE" and self.reached is None and self.within(t.user_attrs.get("simulated")):
                self.reached = t.number

    def within(self, simulated) -> bool:
        """Every weighted target point within ``stop_within`` (relative) of its lab value."""
        if self.stop_within is None or simulated is None:
            return False
        for p, s in zip(self.target.points, simulated):
            if p.weight > 0 and (
                s is None or not math.isfinite(s) or abs(s - p.value) > self.stop_within * abs(p.value)
            ):
                return False
        return True

    # -- trials -------------------------------------------------------------------------
    def _dists(self):
        from optuna.distributions import FloatDistribution

        return {f"u{i}": FloatDistribution(0.0, 1.0) for i in range(len(self.params))}

    def polish_steps(self) -> list:
        """The finite-difference steps the stored polish trials ran with (None: a trial from before the
        step was recorded), sorted, None last."""
        used = {t.user_attrs.get("fd_step") for t in self.study.trials if t.user_attrs.get("phase") == "polish"}
        return sorted(used, key=lambda x: (x is None, x or 0.0))

    def n_trials(self) -> int:
        return sum(t.state.name in ("COMPLETE", "FAIL") for t in self.study.trials)

    def _run(self, trials: list, phases: list) -> list:
        """Run asked trials as one batch; tell each; residual vectors in order."""
        named = []
        for t in trials:
            u = [t.params[f"u{i}"] for i in range(len(self.params))]
            named.append((f"trial-{t.number:04d}", from_unit(self.params, u), u))
        t0 = time.time()
        records = self.run_points([(n, v) for n, v, _ in named])
        out = []
        for t, phase, (name, values, u), rec in zip(trials, phases, named, records):
            ok = rec["status"] in ("finished", "skipped")
            if rec["status"] == "finished":
                self.new_runs += 1
            sim = rec["summary"]["simulated"] if ok else [None] * len(self.target.points)
            r = residuals(self.target, sim, self.objective)
            parts = objective_parts(self.target, sim, self.objective)
            attrs = {
                "u": u,
                "values": values,
                "phase": phase,
                "residuals": r.tolist(),
                "simulated": sim,
                "run": name,
                "status": rec["status"],
                "error": rec.get("error"),
                "max_abs_error": parts["max_abs_error"],
                "wall_s": rec.get("wall_s"),
                "fd_step": self.fd_step if phase == "polish" else None,
            }
            for k, v in attrs.items():
                t.set_user_attr(k, v)
            if ok:
                self.study.tell(t, parts["objective"])
                if self.reached is None and self.within(sim):
                    self.reached = t.number
            else:
                import optuna

                self.study.tell(t, state=optuna.trial.TrialState.FAIL)
            self.cache[_key(u)] = r
            out.append(r)
            self.log(
                f"{name} [{phase}] {', '.join(f'{p.path}={values[p.path]:.6g}' for p in self.params)}: "
                + (f"objective {parts['objective']:.4g}" if ok else f"FAILED ({rec.get('error')})")
            )
        self.log(f"  batch of {len(trials)} in {time.time() - t0:.1f} s")
        return out

    def resume_unfinished(self) -> None:
        """Trials left running (or queued) by a killed calibration: run them again with the same values.

        Their run directories are kept: a run that had finished is skipped by the batch (same
        input hash), one cut short resumes its engine steps from their checkpoints.
        """
        import optuna

        waiting = [t for t in self.study.trials if t.state == optuna.trial.TrialState.WAITING]
        asked = [self.study.ask(self._dists()) for _ in waiting]
        running = [t for t in self.study.trials if t.state == optuna.trial.TrialState.RUNNING]
        # a calibration killed while a trial's values were being stored leaves it with some of them
        # only: it cannot run again with the same values, so it is marked failed (it counts in the budget)
        names = [f"u{i}" for i in range(len(self.params))]
        for t in [t for t in running if not all(n in t.params for n in names)]:
            self.study.tell(t.number, state=optuna.trial.TrialState.FAIL)
            self.log(f"trial-{t.number:04d}: killed before all its values were stored; marked failed")
        running = [t for t in running if all(n in t.params for n in names)]
        # a Trial handle on a stored running trial (optuna has no public accessor; its id is FrozenTrial's)
        objs = [
            optuna.trial.Trial(self.study, t._trial_id) for t in running if t.number not in {a.number for a in asked}
        ] + asked
        if objs:
            self.log(f"resuming {len(objs)} unfinished trial(s): {', '.join(str(t.number) for t in objs)}")
            phases = [t.user_attrs.get("phase", "explore") for t in objs]
            self._run(objs, phases)

    def evaluate(self, us: list, phase: str) -> list:
        """Residual vectors at unit points ``us``: stored ones from the journal, the rest as one batch."""
        todo = [u for u in dict.fromkeys(_key(u) for u in us) if u not in self.cache]
        if self.reached is not None:
            raise TargetReached
        if self.n_trials() + len(todo) > self.budget:
            raise BudgetExhausted
        if todo:
            trials = []
            for u in todo:
                self.study.enqueue_trial(
                    {f"u{i}": x for i, x in enumerate(u)}, user_attrs={"phase": phase}, skip_if_exists=False
                )
                trials.append(self.study.ask(self._dists()))
            self._run(trials, [phase] * len(trials))
            if self.reached is not None:
                raise TargetReached
        return [self.cache[_key(u)] for u in us]

    # -- the two phases -------------------------------------------------------------------
    def explore(self, n_explore: int, workers: int, start_u=None) -> None:
        """TPE trials until ``n_explore`` have run (the case's own values first, when inside the box)."""
        if start_u is not None and self.n_trials() == 0 and _key(start_u) not in self.cache:
            with contextlib.suppress(TargetReached):
                self.evaluate([start_u], "start")
        while self.reached is None and self.n_trials() < min(n_explore, self.budget):
            k = min(workers, n_explore - self.n_trials(), self.budget - self.n_trials())
            trials = [self.study.ask(self._dists()) for _ in range(k)]
            for t in trials:
                t.set_user_attr("phase", "explore")
            self._run(trials, ["explore"] * k)

    def polish(self, u0) -> dict:
        """Trust-region least squares from ``u0`` within the unit box; stops at convergence or budget."""
        from scipy.optimize import least_squares

        k = len(self.params)

        def fun(u):
            return self.evaluate([np.clip(u, 0, 1)], "polish")[0]

        def jac(u):
            u = np.clip(np.asarray(u, float), 0, 1)
            h = self.fd_step
            steps = [h if u[i] + h <= 1 else -h for i in range(k)]
            pts = [u + steps[i] * np.eye(k)[i] for i in range(k)]
            r0 = fun(u)
            rs = self.evaluate(pts, "polish")
            return np.column_stack([(r - r0) / s for r, s in zip(rs, steps)])

        try:
            sol = least_squares(
                fun,
                np.asarray(u0, float),
                jac=jac,
                bounds=(0.0, 1.0),
                method="trf",
                xtol=1e-3,
                ftol=1e-4,
                gtol=1e-8,
                max_nfev=1000,
            )
            return {
                "stopped": "converged",
                "message": sol.message,
                "status": int(sol.status),
                "jacobian": sol.jac.tolist(),
                "u": sol.x.tolist(),
            }
        except BudgetExhausted:
            return {"stopped": "budget", "message": "evaluation budget spent", "status": None, "jacobian": None}
        except TargetReached:
            return self.target_reached()

    def target_reached(self) -> dict:
        """The polish record of a search ended by ``stop_within``."""
        return {
            "stopped": "target",
            "message": f"trial {self.reached} is within {100 * self.stop_within:g} % of the lab at every point",
            "status": None,
            "jacobian": None,
        }

    def best(self):
        """The finished trial of lowest objective; with ``stop_within``, among those that meet it if any do."""
        done = [t for t in self.study.trials if t.state.name == "COMPLETE"]
        meeting = [t for t in done if self.within(t.user_attrs.get("simulated"))]
        pool = meeting or done
        return min(pool, key=lambda t: t.value) if pool else None


def polish_start(search: Search):
    """The start of the polish: the best trial of the start and exploration phases."""
    done = [t for t in search.study.trials if t.state.name == "COMPLETE" and t.user_attrs.get("phase") != "polish"]
    if not done:
        return None
    best = min(done, key=lambda t: t.value)
    return best.user_attrs["u"]


def local_sensitivity(jacobian) -> list | None:
    """Per parameter, ``||dr/du_i||``: how far the residuals move over a parameter's whole range."""
    if jacobian is None:
        return None
    return [float(math.sqrt(sum(row[i] ** 2 for row in jacobian))) for i in range(len(jacobian[0]))]
