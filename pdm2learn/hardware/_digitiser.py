"""The simulated sensor controller's digitiser: a scene's waveforms as ADC codes.

One model for every simulated rig (the pty emulator and the in-process
virtual rig): the scene is rendered on a
:class:`~pdm2learn.simulation.VirtualSensor` of the controller's settings at
the rig's true pose and quantised to int16 codes of :data:`LSB` volts.
"""

import numpy as np

from pdm2learn.simulation import FocusedAperture, VirtualSensor

__all__ = ["LSB", "RATES", "SceneDigitiser"]

LSB = 1 / 2048  # sensor units (V) per ADC code
RATES = (2_500_000, 20_000_000)  # Hz, the sample rates the controller accepts


class SceneDigitiser:
    """Renders and digitises the waveforms of a scene.

    Parameters
    ----------
    scene : RigScene
        What the sensor looks at; ``scene.beam == "aperture"`` selects the
        focused-aperture beam model.
    temperature : float
        Air temperature in °C.
    """

    def __init__(self, scene, temperature):
        self.scene = scene
        self.temperature = temperature
        self._sensors = {}

    def sensor(self, fs, n_samples, n_average):
        """The virtual sensor of these settings (Hz, samples, shots), built once."""
        key = (fs, n_samples, n_average)
        if key not in self._sensors:
            aperture = FocusedAperture() if self.scene.beam == "aperture" else None
            self._sensors[key] = VirtualSensor(
                fs=fs,
                duration=n_samples / fs,
                n_average=n_average,
                temperature=self.temperature,
                aperture=aperture,
            )
        return self._sensors[key]

    def shoot(self, stage, theta, fs, n_samples, n_average, random_state):
        """One digitised waveform, the head truly at ``stage``, the table at ``theta``.

        Parameters
        ----------
        stage : array-like of shape (3,)
            True head position in mm.
        theta : float
            True table angle in rad.
        fs, n_samples, n_average
            The controller's sample rate (Hz), record length and averaging.
        random_state : numpy.random.RandomState
            The sensor noise.

        Returns
        -------
        samples : ndarray of int16, shape (n_samples,)
            ADC codes (times :data:`LSB`: volts), clipped to the int16 range.
        clipped : bool
            Whether any sample was out of that range.

        Raises
        ------
        ValueError
            The scene cannot render this pose.
        """
        sensor = self.sensor(fs, n_samples, n_average)
        wave = self.scene.render(stage, theta, sensor, random_state=random_state)
        codes = np.round(wave / LSB)
        clipped = bool(np.any(np.abs(codes) > 32767))
        return np.clip(codes, -32768, 32767).astype("<i2"), clipped
