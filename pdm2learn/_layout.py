"""The default rig layout: where the turntable, its objects and the sensor stand.

Plain numbers, shared by the simulated scenes (what the emulated and virtual
rigs look at) and the scan plans' defaults, so that a default plan points the
sensor at the default scene. On a real rig, give the plans your own positions.

The hidden pose is the paper's Table I: the beam direction ``V`` in the stage
frame, the turntable axis ``N`` and a point ``CENTER`` of the axis (mm). The
stage reaches the turntable from -y; the beam points along about +y.
"""

import math

V = (0.0656, 0.9955, -0.0678)
N = (-0.0007, 0.0022, 0.9999)
CENTER = (235.21, 288.17, 0.0)  # mm

# Flat targets (ranging plate, glass slide, angled block) stand with their
# front face through the turntable axis, square to the stage's y axis at
# table angle 0; FACE_HEIGHT is the height (mm) the plans range them at.
FACE_HEIGHT = 30.0  # mm

# The material carousel: flat samples whose front faces are CAROUSEL_RADIUS mm
# in front of the axis, one per sector; the plan turns each one to the sensor.
CAROUSEL_RADIUS = 15.0  # mm

# The calibration rig (pencil lead, 0.25 mm radius): the vertical filament for
# edge frames stands EDGE_OFFSET (stage X, Y at table angle 0, mm) from the
# axis, EDGE_LENGTH mm tall, its frames' middle row EDGE_HEIGHT mm up. The
# emulated rig also shows the horizontal filament for tip frames, its tip at
# TIP (mm from CENTER, stage axes, table angle 0), held above the vertical
# one's top so that a tip raster sees only the tip and an edge raster only
# the edge (a lab swaps one filament for the other instead).
EDGE_OFFSET = (3.0, -8.0)  # mm
EDGE_LENGTH = 15.0  # mm
EDGE_HEIGHT = 5.0  # mm
TIP = (2.0, -12.0, 25.0)  # mm

# The turntable's angle noise: the standard deviation of where it stops (and
# so of its reading) about the commanded angle, 0.05°. The simulated rigs draw
# their table errors with it and the calibrator's noise model defaults to it.
THETA_STD = math.radians(0.05)  # rad
