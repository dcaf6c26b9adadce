"""The topics, message types and frames a scan is published under (docs/interop.md)."""

__all__ = ["FRAMES", "TOPICS"]

# Frames (REP 103: metres, radians, right-handed; REP 105-style names).
FRAMES = {
    # The stage's axes as the firmware reports them, origin at its home.
    "stage": "pdm2_stage",
    # The sensor head: at the stage position, x along the beam when calibrated.
    "sensor": "pdm2_sensor",
    # The turntable (object) frame of the calibration: origin on the axis,
    # z along it, turning with the table.
    "object": "pdm2_object",
}

# topic: (message type, what it carries).
TOPICS = {
    "/pdm2/scan": ("std_msgs/msg/String", "the scan file's metadata, JSON, once"),
    "/pdm2/shot": ("std_msgs/msg/String", "the shot's row of the shot table, JSON"),
    "/pdm2/waveform": ("std_msgs/msg/Float32MultiArray", "the waveform in volts"),
    "/joint_states": ("sensor_msgs/msg/JointState", "stage axes (m), turntable (rad)"),
    "/tf": ("tf2_msgs/msg/TFMessage", "stage → sensor, stage → object"),
    "/pdm2/range/oa": ("sensor_msgs/msg/Range", "optoacoustic distance"),
    "/pdm2/range/us": ("sensor_msgs/msg/Range", "ultrasound distance"),
    "/pdm2/points": ("sensor_msgs/msg/PointCloud2", "the shot's object-frame points"),
    "/pdm2/material": ("std_msgs/msg/String", "the predicted material"),
}

JOINTS = ("stage_x", "stage_y", "stage_z", "turntable")
MODALITIES = ("oa", "us")
