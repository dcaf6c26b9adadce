"""The paper's experiments, runnable on the virtual sensor or on recorded data."""

from pdm2learn.experiments._calibration import (
    calibration_experiment,
    calibration_table,
    format_calibration_table,
)
from pdm2learn.experiments._materials import (
    material_experiment,
    plot_material_confusion,
)
from pdm2learn.experiments._ranging import plot_ranging, ranging_experiment
from pdm2learn.experiments._reconstruction import (
    plot_household_objects,
    reconstruct_object,
)

__all__ = [
    "calibration_experiment",
    "calibration_table",
    "format_calibration_table",
    "material_experiment",
    "plot_household_objects",
    "plot_material_confusion",
    "plot_ranging",
    "ranging_experiment",
    "reconstruct_object",
]
