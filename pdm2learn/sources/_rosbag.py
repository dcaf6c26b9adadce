"""Playing a ROS 2 bag of a scan back through the scanner, as if it were the rig."""

from typing import TYPE_CHECKING

from pdm2learn.sources._replay import ReplayRig

if TYPE_CHECKING:
    from collections.abc import Iterator

    from sklearn.utils import Bunch

    from pdm2learn.hardware import Shot

__all__ = ["RosbagReplay"]


class RosbagReplay(ReplayRig):
    """A bag written by ``pdm2 export`` played back as if it were the rig.

    Like :class:`ReplayRig` for a scan file: every move arrives where the
    bag's shots say the stage did, every trigger returns the next recorded
    waveform, so the scan file it writes holds the recording's shot table,
    waveforms and settings (``pdm2learn.interop.load_rosbag`` reads the
    bag). Needs the ``ros`` extra (``pip install 'pdm2learn[ros]'``).

    From the command line, ``--replay`` makes ``pdm2 scan`` run the bag's
    own plan::

        pdm2 scan --source rosbag --source-option path=BAG --replay BAG -o scan.h5

    Parameters
    ----------
    path : str or Path
        The bag folder.
    **settings
        Acquisition settings as ``pdm2 scan`` passes them to every source
        (``fs``, ``n_samples`` …). A recording's settings are what they
        were, so these are kept (``settings``) but not applied.

    Attributes
    ----------
    plan : ScanPlan
        The recording's plan: a replay runs it, or a plan equal to it.
    """

    def __init__(self, path, **settings):
        super().__init__(path)
        self.settings = settings

    @property
    def data(self):
        if self._data is None:
            from pdm2learn.interop import load_rosbag

            self._data = load_rosbag(self.path)
        return self._data

    def scan(self, plan, start=0) -> "Iterator[Shot]":
        self._check_plan(plan)
        return super().scan(plan, start)

    def acquire(self, plan, path, **options) -> "Bunch":
        self._check_plan(plan)
        return super().acquire(plan, path, **options)

    def _check_plan(self, plan):
        if plan != self.plan:
            raise ValueError(
                f"the bag {self.path} recorded {self.plan!r}, not {plan!r}; replay "
                "its own plan (source.plan; pdm2 scan --replay BAG)."
            )

    def metadata(self) -> dict:
        return {**super().metadata(), "source": "rosbag"}

    def close(self) -> None:
        # The bag was read whole: nothing stays open.
        self._data = None
        self._scanner = None
