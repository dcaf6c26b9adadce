"""Names the command line offers as choices, kept here so that ``--help`` does
not import the simulator that defines them (tests/test_cli.py pins them to
``pdm2learn.datasets``)."""

# The keys of pdm2learn.datasets._objects.OBJECTS, in its order.
OBJECT_NAMES = (
    "aluminium_block",
    "steel_bottle",
    "glass_bottle",
    "plastic_box",
    "paper_box",
    "apple",
    "black_foam",
)

# pdm2learn.simulation.SCENES: what the emulated and virtual rigs can show.
SCENE_NAMES = (
    *OBJECT_NAMES,
    "calibration_rig",
    "ranging_target",
    "glass_slide",
    "materials",
    "copper_wire",
    "tungsten_wire",
    "angled_block",
)

# The plans of pdm2learn.hardware._plans.PLANS, then the general ones.
PLAN_NAMES = ("ranging", "materials", "calibration", "object", "wire", "angle",
              "raster", "rotary")  # fmt: skip

# sorted(pdm2learn.datasets.MATERIAL_SETS).
MATERIAL_SET_NAMES = ("challenging", "daily", "thickness")
