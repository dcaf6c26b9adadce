"""The ranging pipeline: waveforms → distance."""

from sklearn.pipeline import Pipeline

from pdm2learn.fusion import ModalityFusion
from pdm2learn.plugins import load
from pdm2learn.preprocessing import BandPassFilter

__all__ = ["make_ranging_pipeline"]


def make_ranging_pipeline(
    fs, tof="cross-correlation", rectifier="polynomial", **params
) -> Pipeline:
    """Build the paper's ranging chain as a scikit-learn ``Pipeline``.

    Steps: ``bandpass`` (:class:`~pdm2learn.preprocessing.BandPassFilter`),
    ``tof`` (times of flight), ``rectify`` (ToF → distance per modality) and
    ``fusion`` (:class:`~pdm2learn.fusion.ModalityFusion`). The ToF estimator and
    the rectifier are chosen by their plugin names (``pdm2 plugins`` lists them),
    so a third-party method drops in by name.

    Parameters
    ----------
    fs : float
        Sampling rate of the waveforms in Hz.
    tof : str, default="cross-correlation"
        Entry-point name in the ``pdm2learn.tof`` group.
    rectifier : str, default="polynomial"
        Entry-point name in the ``pdm2learn.rectifiers`` group.
    **params
        Step parameters in ``Pipeline.set_params`` form, e.g. ``bandpass__low``,
        ``tof__window_margin``, ``rectify__degree``.

    Returns
    -------
    pipeline : Pipeline
        ``fit(waveforms, distance_mm)``; ``predict(waveforms)`` → fused distance
        (n,) in mm; ``transform(waveforms)`` → ``d_oa``, ``d_us`` and the fused
        ``d`` in mm.

    Examples
    --------
    >>> from pdm2learn.datasets import make_ranging
    >>> from pdm2learn.pipeline import make_ranging_pipeline
    >>> train, test = make_ranging(random_state=0), make_ranging(random_state=1)
    >>> ranging = make_ranging_pipeline(train.fs).fit(train.waveforms, train.distance)
    >>> abs(ranging.predict(test.waveforms) - test.distance).max() < 0.05
    np.True_
    """
    tof_class = load("tof", tof)
    tof_step = tof_class(fs=fs) if "fs" in tof_class().get_params() else tof_class()
    pipeline = Pipeline(
        [
            ("bandpass", BandPassFilter(fs=fs)),
            ("tof", tof_step),
            ("rectify", load("rectifiers", rectifier)()),
            ("fusion", ModalityFusion()),
        ]
    )
    return pipeline.set_params(**params)
