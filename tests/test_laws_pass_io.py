"""The law pass's bulk access without YADE: reads keep the order of the objects, and a pass pauses
Python's garbage collector and gives it back as it found it, also when the pass fails."""

from __future__ import annotations

import gc

import numpy as np
import pytest

from pavedem.yade_scripts.runtime.laws.engine import LawExtension
from pavedem.yade_scripts.runtime.laws.groups import read_scalars, read_vectors


class _Vector:
    """Stands in for YADE's Vector3: ``__getinitargs__`` gives the three components."""

    def __init__(self, *xyz):
        self.xyz = xyz

    def __getinitargs__(self):
        return self.xyz


class _Contact:
    def __init__(self, i: int):
        self.force = _Vector(float(i), 2.0 * i + 0.5, -i / 3.0)
        self.depth = i / 7.0


def test_reads_keep_the_order_and_values_of_distinct_objects():
    objs = [_Contact(i) for i in (3, 0, 4, 1, 2)]
    vectors = read_vectors(objs, "force")
    assert vectors.dtype == np.float64 and vectors.shape == (5, 3)
    assert vectors.tolist() == [list(o.force.xyz) for o in objs]
    scalars = read_scalars(objs, "depth")
    assert scalars.dtype == np.float64 and scalars.tolist() == [o.depth for o in objs]
    assert read_vectors([], "force").shape == (0, 3) and read_scalars([], "depth").shape == (0,)


def _pass_with(body):
    ext = LawExtension.__new__(LawExtension)  # no scene: only the wrapper around the pass is exercised
    ext._run_pass = body
    return ext


def test_a_pass_pauses_the_garbage_collector_and_gives_it_back():
    seen = []
    ext = _pass_with(lambda: seen.append(gc.isenabled()))
    assert gc.isenabled()
    ext.run_pass()
    assert seen == [False] and gc.isenabled()

    def fails():
        raise RuntimeError("contact force out of bounds")

    with pytest.raises(RuntimeError):
        _pass_with(fails).run_pass()
    assert gc.isenabled()

    gc.disable()  # a caller that had switched it off keeps it off
    try:
        ext.run_pass()
        assert seen == [False, False] and not gc.isenabled()
    finally:
        gc.enable()
