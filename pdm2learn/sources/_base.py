"""The contract of a source: something that runs scan plans into scan files."""

import abc
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from collections.abc import Iterator

    from sklearn.utils import Bunch

    from pdm2learn.hardware import Scanner, Shot

__all__ = ["Source"]

CAPABILITIES = ("hardware", "emulated", "scene", "replay", "resume")


class Source(abc.ABC):
    """A way to record scans: the rig over serial, its emulator, the simulator…

    This is the contract of the source stage (``pdm2learn.sources`` plugins),
    which :func:`pdm2learn.utils.estimator_checks.check_source` checks.

    A source takes a :class:`~pdm2learn.hardware.ScanPlan` and either yields
    its :class:`~pdm2learn.hardware.Shot` objects (:meth:`scan`) or writes them
    to a scan file (:meth:`acquire`, with the scan file's guarantees: one
    writer, a checksum per shot, nothing acknowledged lost on a crash, resume
    only with the same acquisition). It says what it can do in
    ``capabilities``, a subset of:

    ``"hardware"``
        drives real devices; ``"emulated"`` speaks the real serial protocols
        to emulated devices; ``"scene"`` records a simulated scene whose truth
        goes into the scan's metadata; ``"replay"`` plays back a recorded
        file; ``"resume"`` can continue an interrupted file.

    A source is a context manager: :meth:`close` releases its devices.

    Notes
    -----
    To write a source, subclass it, implement :meth:`scanner` (return a
    :class:`~pdm2learn.hardware.Scanner` over your devices — anything with the
    methods the scanner calls on its motion, sensor and turntable — built with
    ``provenance=self.metadata()``) and set ``capabilities``; register the class under
    ``[project.entry-points."pdm2learn.sources"]``. ``pdm2 scan --source NAME``
    then finds it; its constructor's keyword arguments come from
    ``--source-option KEY=VALUE``.
    """

    capabilities = frozenset()

    @abc.abstractmethod
    def scanner(self) -> "Scanner":
        """The :class:`~pdm2learn.hardware.Scanner` that runs plans on this source."""

    def metadata(self) -> dict:
        """What the scan files of this source record about it (JSON-able)."""
        return {"source": type(self).__name__}

    def scan(self, plan, start=0) -> "Iterator[Shot]":
        """Yield the shots of ``plan`` from shot ``start``."""
        yield from self.scanner().scan(plan, start)

    def acquire(
        self, plan, path, resume=False, progress=None, salvage=False, on_shot=None
    ) -> "Bunch":
        """Run ``plan`` into the scan file ``path``; see ``Scanner.acquire``."""
        return self.scanner().acquire(plan, path, resume=resume, progress=progress,
                                      salvage=salvage, on_shot=on_shot)  # fmt: skip

    @abc.abstractmethod
    def close(self) -> None:
        """Release the devices (idempotent)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
