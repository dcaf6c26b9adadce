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

# sorted(pdm2learn.datasets.MATERIAL_SETS).
MATERIAL_SET_NAMES = ("challenging", "daily", "thickness")
