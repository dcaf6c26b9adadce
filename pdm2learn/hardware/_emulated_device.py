"""One emulated serial device on a pseudo-terminal, served from a thread.

**Reset on open.** A pseudo-terminal has no DTR line. A device in packet mode
(``TIOCPKT``) sees a flush of the port's input queue — which pyserial performs
on every ``open()`` — and takes it as the DTR pulse (:meth:`PtyDevice.on_open`).
"""

import abc
import fcntl
import logging
import os
import select
import struct
import termios
import threading
import tty

__all__ = ["PtyDevice"]

logger = logging.getLogger("pdm2learn.hardware.emulator")

_TIOCPKT_FLUSHREAD = 0x01


class PtyDevice(threading.Thread, abc.ABC):
    """One emulated serial device on a pseudo-terminal (master side).

    ``rig`` provides ``stopping`` (a threading.Event) and ``time_scale``.
    """

    packet_mode = False

    def __init__(self, rig, name):
        super().__init__(name=f"pdm2-emulator-{name}", daemon=True)
        self.rig = rig
        self.master, self._slave = os.openpty()
        tty.setraw(self._slave)
        os.set_blocking(self.master, False)
        if self.packet_mode:
            fcntl.ioctl(self.master, termios.TIOCPKT, struct.pack("i", 1))
        self.path = os.ttyname(self._slave)
        self.closed = False

    def sleep(self, seconds):
        """Simulated wait; returns False if the emulator is stopping."""
        return not self.rig.stopping.wait(seconds * self.rig.time_scale)

    def write(self, data):
        view = memoryview(data)
        while view and not self.closed and not self.rig.stopping.is_set():
            try:
                n = os.write(self.master, view)
                view = view[n:]
            except BlockingIOError:
                select.select([], [self.master], [], 0.05)
            except OSError:
                return

    def close(self):
        if not self.closed:
            self.closed = True
            for fd in (self.master, self._slave):
                try:
                    os.close(fd)
                except OSError:
                    pass

    def run(self):
        try:
            while not self.rig.stopping.is_set() and not self.closed:
                self.poll()
                readable, _, _ = select.select([self.master], [], [], 0.05)
                if not readable:
                    continue
                try:
                    data = os.read(self.master, 65536)
                except (BlockingIOError, InterruptedError):
                    continue
                except OSError:
                    return
                if self.packet_mode:
                    control, data = data[0], data[1:]
                    if control & _TIOCPKT_FLUSHREAD:
                        self.on_open()
                    if control:
                        continue
                self.receive(data)
        except Exception:
            logger.exception("emulated device %s crashed", self.name)
            raise

    def poll(self):
        """Periodic work between reads."""

    def on_open(self):
        """The client flushed its input: it (re)opened the port."""

    @abc.abstractmethod
    def receive(self, data):
        """Handle bytes the client wrote."""

