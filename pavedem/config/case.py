"""The whole case file: name, preset, seed and the specimen, contacts, sensor and test sections."""

from __future__ import annotations

from typing import Any

from pydantic import Field, model_validator

from pavedem.config.contacts import ContactsConfig
from pavedem.config.sensor import SensorConfig
from pavedem.config.specimen import SpecimenConfig
from pavedem.config.validation import StrictModel

__all__ = ["Case", "RunOptions"]


class RunOptions(StrictModel):
    """How to run a case, not what it computes: outside ``inputs.json`` and its hash, in the manifest."""

    threads: int | None = Field(None, ge=1, description="YADE threads per engine run (yade -jN, OMP_NUM_THREADS)")


class Case(StrictModel):
    """A validated case: everything a run needs, SI units throughout."""

    name: str = Field(min_length=1, pattern=r"^[A-Za-z0-9_.-]+$")
    description: str = ""
    preset: str | None = None
    # strict: ``seed = true`` is not 1; below 2**32, as the engines' and SciPy's generators take it
    seed: int = Field(1, ge=0, lt=2**32, strict=True)
    specimen: SpecimenConfig
    contacts: ContactsConfig | None = None
    sensor: SensorConfig | None = None
    test: dict[str, Any] = Field(default_factory=dict, description="the workflow's own parameters")
    run: RunOptions = Field(default_factory=RunOptions, exclude=True, description="[run] options (threads)")

    @model_validator(mode="after")
    def _sensor_in_specimen(self):
        """The sensor sits inside the specimen, and it defines the reserved channel.

        When both ``[sensor]`` and ``specimen.channel`` are given, the channel takes the
        sensor's section and core height (so an edited sensor never sits in a channel of
        another size); only ``clearance_m`` stays the channel's own.
        """
        s = self.sensor
        if s is None or not s.enabled:
            return self
        m = self.specimen.mould
        height = m.height_m
        if 2 * s.half_height_m >= height:  # no core height can hold it: the section is the problem
            size = "diameter_m" if s.section == "circular" else "height_m"
            raise ValueError(
                f"sensor.{size} = {2 * s.half_height_m}: expected a sensor thinner than the specimen "
                f"(specimen.mould.height_m = {height} m)"
            )
        if not (s.half_height_m < s.core_height_m < height - s.half_height_m):
            raise ValueError(
                f"sensor.core_height_m = {s.core_height_m}: expected a sensor inside the specimen, "
                f"{s.half_height_m:.6g} m < core height < {height - s.half_height_m:.6g} m"
            )
        across = m.width_m if m.shape == "prism" else 2 * m.radius_m
        if 2 * s.half_width_m >= across:
            raise ValueError(
                f"sensor section width {2 * s.half_width_m} m: expected less than the specimen's {across} m"
            )
        length = m.length_m if m.shape == "prism" else 2 * m.radius_m
        if s.length_m is not None and s.length_m > length:
            raise ValueError(f"sensor.length_m = {s.length_m}: expected at most the specimen length {length} m")
        _check_sensor_sampling(s, s.length_m or length)
        ch = self.specimen.channel
        if ch is not None:
            self.specimen.channel = ch.model_copy(
                update={
                    "section": s.section,
                    "diameter_m": s.diameter_m,
                    "width_m": s.width_m,
                    "height_m": s.height_m,
                    "core_height_m": s.core_height_m,
                }
            )
        return self


# Most axial FDM zones / OFDR points along a sensor: 250x the paper preset's 400 zones (1 mm over 400 mm)
# and 650x its 154 OFDR points. A typo such as axial_spacing_m = 1e-9 asked for 4e8 zones (tens of GB, and
# a sub-step shrinking with the zone) and was found only when the engine built the grid.
MAX_AXIAL_ZONES = 100_000
MAX_OFDR_POINTS = 100_000


def _check_sensor_sampling(s, length_m: float) -> None:
    """The sensor's axial grid and OFDR read-out: a size the solver and the report can hold."""
    n_axial = length_m / s.grid.axial_spacing_m
    if n_axial > MAX_AXIAL_ZONES:
        raise ValueError(
            f"sensor.grid.axial_spacing_m = {s.grid.axial_spacing_m}: expected at least "
            f"{length_m / MAX_AXIAL_ZONES:.3g} m ({n_axial:.3g} zones along the {length_m} m sensor; at most "
            f"{MAX_AXIAL_ZONES:,})"
        )
    for key in ("sampling_m", "spatial_resolution_m"):
        value = getattr(s.ofdr, key)
        if length_m / value > MAX_OFDR_POINTS:
            raise ValueError(
                f"sensor.ofdr.{key} = {value}: expected at least {length_m / MAX_OFDR_POINTS:.3g} m "
                f"(at most {MAX_OFDR_POINTS:,} along the {length_m} m sensor)"
            )
    if s.ofdr.spatial_resolution_m > length_m:
        raise ValueError(
            f"sensor.ofdr.spatial_resolution_m = {s.ofdr.spatial_resolution_m}: expected a gauge length within "
            f"the {length_m} m sensor"
        )


# Case fields added after runs had been made, with the value that reproduces how such a run ran. A run's
# inputs.json holds every field of its day, so a key it lacks is one added since: `pavedem resume` fills
# it with the former behaviour instead of today's default, and the run's remaining steps run as its
# first ones did (otherwise a step whose parameters changed is made again with the new default).
ADDED_FIELDS = {
    ("sensor", "stable_step"): "bound",  # 2026-12-24: Gershgorin's bound was the only sub-step
    ("sensor", "mass_factor"): 1.0,  # 2026-12-24: the sensor ran at its own mass
}


def without_former_defaults(case: dict) -> dict:
    """A case dump with each field of ``ADDED_FIELDS`` left out where it holds the former behaviour.

    What a batch hashes for its runs: a run made before a field was added hashed a case without
    it, and the same case resumed today (``with_former_defaults`` fills the field with that value)
    must hash alike, or its finished runs would be made again. A field at any other value (today's
    default, a user's choice) stays and is hashed; the dict itself is left as it is."""
    out = dict(case)
    for (section, key), value in ADDED_FIELDS.items():
        if isinstance(out.get(section), dict) and out[section].get(key, object()) == value:
            out[section] = {k: v for k, v in out[section].items() if k != key}
    return out


def with_former_defaults(case: dict) -> dict:
    """A stored case (``inputs.json``'s ``case``) with the fields added since it was written filled in
    as they then behaved (``ADDED_FIELDS``); the stored dict itself is left as it is."""
    out = dict(case)
    for (section, key), value in ADDED_FIELDS.items():
        if isinstance(out.get(section), dict) and key not in out[section]:
            out[section] = {**out[section], key: value}
    return out
