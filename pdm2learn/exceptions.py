"""The warnings and errors pdm2learn raises, in one place.

Filter a warning by its class rather than by its text::

    import warnings
    from pdm2learn.exceptions import MissingModalityWarning

    warnings.filterwarnings("ignore", category=MissingModalityWarning)

The rig, scan-file, plugin and calibration classes are also exported by the
subpackage that raises them (for example ``pdm2learn.hardware.RigError``); both
names are the same class.
"""

__all__ = [
    "BoardReset",
    "CalibrationFitWarning",
    "FirmwareError",
    "MissingModalityWarning",
    "MotionError",
    "MotionTimeout",
    "OutOfRangeWarning",
    "PluginLoadError",
    "RigDisconnected",
    "RigError",
    "SalvageWarning",
    "ScanFileDamaged",
    "ScanFileInUse",
    "SensorError",
    "SensorTimeout",
    "TrainingSlipWarning",
    "TurntableError",
]


class MissingModalityWarning(UserWarning):
    """A modality has no readings in the training data (all ``NaN``).

    Raised by the rectifiers' ``fit`` when a column of times of flight is
    entirely ``NaN`` (for example the ultrasound column of a scan of a target
    that returns no echo): that modality is reported as ``NaN`` afterwards. A
    subclass of :class:`UserWarning`, so filters on ``UserWarning`` still
    catch it.
    """


class OutOfRangeWarning(UserWarning):
    """Pulses lie at the edge of the time-of-flight stage's search windows.

    Raised by :class:`~pdm2learn.tof.CrossCorrelationToF` when a target is
    outside the working range: those readings are reported as ``NaN``. Fit
    with a ``working_range`` that covers the distances you need.
    """


class TrainingSlipWarning(UserWarning):
    """Training readings lie about a carrier cycle off their neighbours'.

    Raised by :meth:`~pdm2learn.tof.CrossCorrelationToF.fit_transform`: the
    readings are left out (``NaN``) and listed in ``training_slips_``; the
    message names the distances. Record more shots there if many slip.
    """


class SalvageWarning(UserWarning):
    """A damaged scan file was read, or rewritten, with its intact shots only.

    Raised by :func:`~pdm2learn.datasets.load_scan` and by a salvaging resume;
    the message says what was damaged and how many shots were dropped.
    """


class CalibrationFitWarning(UserWarning):
    """The calibration's joint fit does not explain its centre points.

    Raised as a warning by
    :class:`~pdm2learn.calibration.TurntableCalibrator` (``check_fit="warn"``)
    when the χ² of the whitened residuals is improbable under the noise model
    (p below 1e-3); the message names the frame to scan again.
    """


class PluginLoadError(ImportError):
    """A registered plugin could not be imported or is not an estimator class.

    The message names the stage, the plugin, its ``module:attr`` target and
    the distribution that registered it; the original exception, if any, is
    chained as ``__cause__``.
    """


class ScanFileDamaged(ValueError):
    """A scan file is truncated, unreadable or holds shots that fail their checksum."""


class ScanFileInUse(OSError):
    """Another process holds the scan file's write lock."""


class RigError(RuntimeError):
    """Base class of every scanning-rig error."""


class RigDisconnected(RigError):
    """A serial device vanished (unplugged, powered off, emulator stopped)."""


class MotionError(RigError):
    """The G-code motion controller refused or failed a command."""


class MotionTimeout(MotionError, TimeoutError):
    """The motion controller did not answer a command in time."""


class BoardReset(MotionError):
    """The motion controller rebooted mid-session: its position is lost."""


class FirmwareError(MotionError):
    """The firmware reported a fatal error (halted, stopped, thermal)."""


class TurntableError(RigError):
    """The turntable did not perform a rotation."""


class SensorError(RigError):
    """The sensor controller refused a command or the link failed."""


class SensorTimeout(SensorError, TimeoutError):
    """The sensor controller did not answer or deliver a waveform in time."""
