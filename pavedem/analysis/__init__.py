"""Post-processing: designs (`designs`), ANOVA and range analysis (`orthogonal`), fits and DFOS calibration
(`calibration`), compression-curve measures (`compression`)."""

# Submodules are imported where used: `designs` needs only numpy, the others pandas and scipy.
__all__ = ["designs", "galois", "orthogonal", "calibration", "tables", "atomic", "compression"]
