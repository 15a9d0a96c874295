"""The `[sensor]` section: an embedded fibre-optic sensor (DFOS) and its OFDR read-out."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from pavedem.config.validation import StrictModel

__all__ = ["SensorConfig", "OfdrConfig", "SensorGridConfig"]


class OfdrConfig(StrictModel):
    """How an OFDR interrogator reports the core strain (dfos-4pb case file defaults)."""

    spatial_resolution_m: float = Field(2.6e-3, gt=0, description="gauge length of the averaging window")
    sampling_m: float = Field(2.6e-3, gt=0, description="spacing of reported points")
    resolution_microstrain: float = Field(1.0, gt=0)
    range_microstrain: float = Field(12000.0, gt=0)


class SensorGridConfig(StrictModel):
    """FDM grid of the sensor: zones across the section and axial zone length."""

    # at most 64 (the paper preset has 6): 64 across makes some 3,200 zones a section
    zones_across: int = Field(4, ge=2, le=64, description="zones across the section (2 to 64)")
    axial_spacing_m: float = Field(0.004, gt=0, description="axial zone length")


class SensorConfig(StrictModel):
    """An embedded sensor: section, position in the specimen, material, grid and read-out.

    The sensor runs along the specimen's long (x) axis, centred in y, with its core
    ``core_height_m`` above the bottom face. The DFOS study's sensor is a 6 mm
    polyurethane cylinder, E = 3000 MPa, nu = 0.25, 1080 kg/m3, 20 mm above the bottom.
    """

    enabled: bool = True
    section: Literal["circular", "rectangular"] = "circular"
    diameter_m: float = Field(6e-3, gt=0, description="circular section diameter")
    width_m: float = Field(6e-3, gt=0, description="rectangular section width (y)")
    height_m: float = Field(6e-3, gt=0, description="rectangular section height (z)")
    length_m: float | None = Field(None, gt=0, description="sensor length; default the specimen length")
    core_height_m: float = Field(0.020, gt=0, description="height of the core line above the bottom face")
    modulus_pa: float = Field(3.0e9, gt=0)
    poisson: float = Field(0.25, gt=-1.0, lt=0.5)
    density_kg_m3: float = Field(1080.0, gt=0)
    grid: SensorGridConfig = SensorGridConfig()
    exchange_every_steps: int = Field(
        3, ge=1, le=100, description="DEM steps between DEM-FDM exchanges (the FDM sub-cycles over the interval)"
    )
    # False since 2026-12-22: a mass-scaled sensor had not come to rest when a stage's hold ended (the
    # balls' forces on its surface summed to up to 20 % of the load on the tiny test beam, 3 % on the
    # quick one); sub-cycled at its own mass it had (below 1 N of 520-2,040 N on the quick beam, 0.3-1.1 % of
    # the load on the tiny one), at no measured extra cost (LAWS.md)
    mass_scaling: bool = Field(
        False,
        description="scale the sensor's masses so one FDM step spans an exchange instead of sub-cycling "
        "(quasi-static runs only; statics unchanged, but the sensor settles later than the beam)",
    )
    mass_factor: float = Field(
        4.0,
        ge=1.0,
        description="multiply the sensor's masses by this factor (quasi-static runs only): the FDM sub-step "
        "grows by its square root, statics unchanged; 4 halves the sub-steps (shown equivalent on the quick "
        "beam: docs/results/dfos-4pb-quick); 1 is the sensor at its own mass",
    )
    stable_step: Literal["bound", "exact"] = Field(
        "exact",
        description="what limits the FDM sub-step: 'exact', the sensor's largest eigenfrequency (Lanczos; "
        "a limit 1.3-1.4x longer, so fewer sub-steps), 'bound', Gershgorin's bound on it (no iteration)",
    )
    ofdr: OfdrConfig = OfdrConfig()

    @model_validator(mode="after")
    def _grid_fits(self):
        across = self.diameter_m if self.section == "circular" else min(self.width_m, self.height_m)
        if across / self.grid.zones_across <= 0:
            raise ValueError("grid.zones_across must leave a positive zone size")
        return self

    @property
    def half_height_m(self) -> float:
        """Half the vertical extent of the section."""
        return 0.5 * (self.diameter_m if self.section == "circular" else self.height_m)

    @property
    def half_width_m(self) -> float:
        """Half the horizontal (y) extent of the section."""
        return 0.5 * (self.diameter_m if self.section == "circular" else self.width_m)
