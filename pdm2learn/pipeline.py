"""The ranging pipeline: waveforms → distance."""

from sklearn.pipeline import Pipeline

from pdm2learn.fusion import ModalityFusion
from pdm2learn.plugins import available, load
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
    so a third-party method drops in by name, or given as estimators.

    Parameters
    ----------
    fs : float
        Sampling rate of the waveforms in Hz.
    tof : str or estimator, default="cross-correlation"
        Entry-point name in the ``pdm2learn.tof`` group (built with ``fs``), or
        a ToF estimator instance, used as given (its ``fs``, if it has one,
        must be ``fs``).
    rectifier : str or estimator, default="polynomial"
        Entry-point name in the ``pdm2learn.rectifiers`` group, or a rectifier
        instance, used as given.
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
    pipeline = Pipeline(
        [
            ("bandpass", BandPassFilter(fs=fs)),
            ("tof", _step("tof", tof, fs)),
            ("rectify", _step("rectifiers", rectifier, fs)),
            ("fusion", ModalityFusion()),
        ]
    )
    return pipeline.set_params(**params)


def _step(stage, spec, fs):
    """The estimator of a step: a plugin built by name, or an instance as given."""
    argument = "tof" if stage == "tof" else "rectifier"
    if isinstance(spec, str):
        cls = load(stage, spec)
        return cls(fs=fs) if "fs" in cls().get_params() else cls()
    if not isinstance(spec, type) and all(
        callable(getattr(spec, m, None)) for m in ("fit", "transform", "get_params")
    ):
        own = spec.get_params().get("fs", fs)
        if own != fs:
            raise ValueError(
                f"The {argument} estimator samples at fs={own!r} Hz but the "
                f"pipeline at fs={fs!r} Hz: give both the waveforms' rate."
            )
        return spec
    hint = f"{spec.__name__}()" if isinstance(spec, type) else "an instance"
    raise TypeError(
        f"{argument} must be the name of a pdm2learn.{stage} plugin (one of "
        f"{', '.join(available(stage))}) or an estimator instance with fit and "
        f"transform (e.g. {hint}), got {spec!r}."
    )
