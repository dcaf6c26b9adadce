"""The rig's emulator on pseudo-terminals, driven through the real serial code."""

from typing import TYPE_CHECKING

from pdm2learn.sources._serial import SerialRig

if TYPE_CHECKING:
    from pdm2learn.hardware import Scanner

__all__ = ["EmulatedRig"]


class EmulatedRig(SerialRig):
    """The scanning rig emulated on pseudo-terminals, rendering a simulated scene.

    A :class:`~pdm2learn.hardware.RigEmulator` (Marlin board and sensor
    controller) is started on first use and driven through the same serial
    clients as the real rig, so a scan exercises every line of the hardware
    path. The scene's description and hidden truth go into each scan file's
    ``scene`` metadata.

    Parameters
    ----------
    scene : str or RigScene, default="aluminium_block"
        What stands on the turntable (``pdm2learn.simulation.SCENES``).
    flavour : {"stock", "marlin2"}, default="stock"
        Firmware the emulated board plays.
    time_scale : float, default=0.0
        Factor on the emulated durations (moves, homing, laser shots); 0 runs
        as fast as possible, 1 in real time.
    faults : Faults or None, default=None
        Faults to inject.
    seed : int, default=0
        Seeds the emulator's noise, errors and faults.
    motion_options, sensor_options : dict or None, default=None
        More arguments of the serial clients (timeouts, retries).
    **settings
        Acquisition settings of :class:`~pdm2learn.hardware.Scanner`.
    """

    capabilities = frozenset({"emulated", "scene", "resume"})

    def __init__(self, scene="aluminium_block", *, flavour="stock", time_scale=0.0,
                 faults=None, seed=0, motion_options=None, sensor_options=None,
                 **settings):  # fmt: skip
        super().__init__(None, None, motion_options=motion_options,
                         sensor_options=sensor_options, **settings)  # fmt: skip
        self.scene = scene
        self.flavour = flavour
        self.time_scale = time_scale
        self.faults = faults
        self.seed = seed
        self.rig = None

    def __repr__(self):
        name = self.scene if isinstance(self.scene, str) else self.scene.name
        return f"{type(self).__name__}({name!r})"

    def scanner(self) -> "Scanner":
        if self.rig is None:
            from pdm2learn.hardware import RigEmulator

            self.rig = RigEmulator(
                self.flavour, scene=self.scene, faults=self.faults,
                time_scale=self.time_scale, seed=self.seed,
            ).start()  # fmt: skip
            self.motion_port = self.rig.motion_port
            self.sensor_port = self.rig.sensor_port
        return super().scanner()

    def metadata(self) -> dict:
        from pdm2learn.simulation import make_scene

        scene = make_scene(self.scene) if isinstance(self.scene, str) else self.scene
        return {"source": "emulated", "scene": scene.to_dict(),
                "emulator": {"flavour": self.flavour, "seed": self.seed}}  # fmt: skip

    def close(self) -> None:
        super().close()
        if self.rig is not None:
            self.rig.stop()
            self.rig = None
