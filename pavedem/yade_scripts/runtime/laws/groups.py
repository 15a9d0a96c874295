"""Per-contact NumPy state of one contact model and its pass update: the shared base and the linear group.

The parallel bond and Burgers groups are in ``pbond_group.py`` and ``burgers_group.py``.
"""

# Engine side: standard library and numpy only. YADE objects are touched only through the
# cached Interaction / IPhys / IGeom wrappers handed in by the extension engine.

from __future__ import annotations

from itertools import chain
from operator import attrgetter

import numpy as np

from pavedem.yade_scripts.runtime.laws.models import LinearModel

__all__ = ["LinearGroup", "BIG", "read_vectors", "read_scalars", "write_vectors"]

BIG = 1.0e100  # adhesion that never trips (YADE squares it: stays finite)


def read_vectors(objs, attr: str) -> np.ndarray:
    """(n, 3) array of the Vector3 attribute ``attr`` of each object.

    ``Vector3.__getinitargs__()`` gives the three floats in one call: about 1.4 us per
    object against 2.1 us for indexing the three components (YADE 2023.02a, 2026-12-17,
    under load). The floats stream into the array (``np.fromiter``) instead of through a
    list of tuples: 0.64 against 0.83 us per object on 50,700 contacts (2026-12-22, best of
    5, beside two YADE runs; the same values).
    """
    n = len(objs)
    if not n:
        return np.zeros((0, 3))
    values = chain.from_iterable(v.__getinitargs__() for v in map(attrgetter(attr), objs))
    return np.fromiter(values, float, 3 * n).reshape(n, 3)


def read_scalars(objs, attr: str) -> np.ndarray:
    """(n,) array of the float attribute ``attr`` of each object.

    ``np.fromiter`` over ``attrgetter``: 0.19 against 0.52 us per object for
    ``np.array([o.attr for o in objs])`` on 50,700 contacts (measured, YADE 2023.02a).
    """
    return np.fromiter(map(attrgetter(attr), objs), float, len(objs))


def write_vectors(objs, attr: str, values: np.ndarray) -> None:
    """Set the Vector3 attribute ``attr`` of each object from the rows of ``values``.

    A list of three floats converts to a Vector3 on assignment: about 0.9 us per object,
    half the cost of building a ``Vector3`` first (the same values, bit for bit).
    """
    for o, v in zip(objs, values.tolist()):
        setattr(o, attr, v)


class _Group:
    """Contacts of one model kind: ids, cached YADE wrappers, parameter and state arrays.

    ``arrays`` names every per-contact numpy array (first axis = contact) so that
    appending, compacting and checkpointing treat them alike.
    """

    kind = "base"
    arrays: tuple = ("id1", "id2", "model", "state")

    def __init__(self):
        for name in self.arrays:
            setattr(self, name, self._empty(name))
        self.inter: list = []
        self.phys: list = []
        self.geom: list = []
        # YADE's Interaction.iterMadeReal at adoption: a contact that separates and touches
        # again between two passes keeps its Interaction (isReal again) but gets a new stock
        # IPhys from the Ip2 functor, so "alive" also means "the same contact as adopted"
        self.made = np.zeros(0, dtype=np.int64)

    def _empty(self, name):
        shape = (0, 3) if name.startswith("v_") else (0,)
        dtype = np.int64 if name in ("id1", "id2", "model") else (np.int8 if name == "state" else float)
        return np.zeros(shape, dtype=dtype)

    def __len__(self):
        return len(self.id1)

    def append(self, inter: list, values: dict) -> None:
        for name in self.arrays:
            new = np.asarray(values[name], dtype=getattr(self, name).dtype)
            setattr(self, name, np.concatenate([getattr(self, name), new]))
        self.inter.extend(inter)
        self.phys.extend(i.phys for i in inter)
        self.geom.extend(i.geom for i in inter)
        self.made = np.concatenate([self.made, _made_real(inter)])

    def keep(self, mask: np.ndarray) -> None:
        for name in self.arrays:
            setattr(self, name, getattr(self, name)[mask])
        idx = np.flatnonzero(mask).tolist()
        self.inter = [self.inter[i] for i in idx]
        self.phys = [self.phys[i] for i in idx]
        self.geom = [self.geom[i] for i in idx]
        self.made = self.made[mask]

    def alive(self, remade_is_gone=None) -> np.ndarray:
        """True where the adopted contact still exists: real, and not re-made since adoption.

        YADE sets ``iterMadeReal`` to -1 when an interaction stops being real (measured on
        2023.02a), so one read tells both (``made`` is -1 where the contact was already gone
        when adopted or restored): 0.39 us per contact against 0.53 with ``isReal`` as well.
        ``remade_is_gone``: a mask of the contacts a re-make ends (default all); the others
        live on while real.
        """
        made = self.made.tolist()
        if remade_is_gone is None:
            return np.fromiter(
                (m >= 0 and i.iterMadeReal == m for i, m in zip(self.inter, made)), bool, len(self.inter)
            )
        return np.fromiter(
            (
                m >= 0 and (i.iterMadeReal == m if g else i.iterMadeReal >= 0)
                for i, m, g in zip(self.inter, made, remade_is_gone.tolist())
            ),
            bool,
            len(self.inter),
        )

    def get_state(self) -> dict:
        # ``made`` too: YADE's O.save keeps iterMadeReal, so a contact re-made between the last
        # pass and the checkpoint is still told apart after a resume
        return {**{name: getattr(self, name).copy() for name in self.arrays}, "made": self.made.copy()}

    def set_state(self, st: dict, interactions) -> None:
        for name in self.arrays:
            setattr(self, name, np.asarray(st[name]).copy())
        self.inter = [_lookup(interactions, int(a), int(b)) for a, b in zip(self.id1, self.id2)]
        self.phys = [i.phys if i is not None and i.isReal else None for i in self.inter]
        self.geom = [i.geom if i is not None and i.isReal else None for i in self.inter]
        now = _made_real(self.inter)  # -1 where the contact is gone now
        # as adopted (a contact re-made before the checkpoint is still told apart); checkpoints
        # written before ``made`` was saved: the contacts as they are now
        self.made = np.where(now >= 0, np.asarray(st["made"], np.int64), -1) if "made" in st else now

    def update(self, h_s: float, ext) -> None:
        """One pass over the group's contacts (``ext`` gives time, recorder and options)."""


def _made_real(inter: list) -> np.ndarray:
    """Each interaction's ``iterMadeReal`` (-1 for a missing or unreal one)."""
    return np.fromiter((i.iterMadeReal if i is not None and i.isReal else -1 for i in inter), np.int64, len(inter))


def _lookup(interactions, id1: int, id2: int):
    """The interaction id1-id2 or None (YADE raises when it does not exist)."""
    try:
        return interactions[id1, id2]
    except (IndexError, KeyError, RuntimeError):
        return None


def _set_scalar(phys, attr, values):
    for p, v in zip(phys, np.asarray(values, float).tolist()):
        setattr(p, attr, v)


def _set_flag(phys, attr, value: bool):
    for p in phys:
        setattr(p, attr, value)


class LinearGroup(_Group):
    """PFC linear contacts: stiffness set once at adoption, then YADE's C++ law does everything."""

    kind = "linear"
    arrays = _Group.arrays + ("kn", "ks", "mu")

    @staticmethod
    def values(model: LinearModel, r1, r2, wall) -> dict:
        kn, ks = model.linear_stiffness(r1, r2, wall)
        return {"kn": kn, "ks": ks, "mu": np.full(len(kn), model.friction)}

    def init_physics(self, sel: slice, keep_force: bool = False) -> None:
        """Set the model's stiffness and friction on the contacts ``sel``.

        ``keep_force``: a contact formed (or formed again) between two passes has carried
        YADE's stock stiffness since it touched; the pass keeps its normal force,
        ``Fn = kn_stock (un - unp_stock) = kn (un - unp)``, so ``unp = un - Fn / kn``, and the
        model's stiffness acts on the increments from there. Without it the force jumped by
        ``kn / kn_stock`` at adoption (15x for Table 7's rollers), which rang a beam at every
        re-touch of a roller.
        """
        phys = self.phys[sel]
        unp = np.zeros(len(phys))
        if keep_force:
            un = read_scalars(self.geom[sel], "penetrationDepth")
            fn = np.array([p.kn * (u - p.unp) for p, u in zip(phys, un.tolist())], float)
            unp = un - np.maximum(fn, 0.0) / self.kn[sel]
        _set_scalar(phys, "kn", self.kn[sel])
        _set_scalar(phys, "ks", self.ks[sel])
        _set_scalar(phys, "tangensOfFrictionAngle", self.mu[sel])
        for p in phys:
            p.kr = 0.0
            p.ktw = 0.0
            p.momentRotationLaw = False
            p.normalAdhesion = 0.0
            p.shearAdhesion = 0.0
            p.cohesionBroken = True
            p.fragile = False
        _set_scalar(phys, "unp", unp)
