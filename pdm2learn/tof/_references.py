"""Reference pulses learned along the range, for the second, matched pass.

A pulse changes shape with distance (defocus, the transducer's modes decaying
at their own rates), so one reference pulse, learned where the pulses are
strongest, matches the ends of the range poorly: the correlation there is
lower (less SNR) and its peak wanders more with noise. Once the first pass has
placed a pulse on the right carrier cycle, a second pass correlates it, over
one cycle only, with the reference learned at its own arrival time.

Each reference is the average of the training pulses of a stretch of the
range, every one shifted (by a fraction of a sample, in the Fourier domain) so
that its first-pass arrival falls on the reference's centre. The second pass
therefore reads, on average over that stretch, the arrival the first pass
read: the readings stay continuous from one reference to the next while each
shot is measured with a pulse of its own shape.
"""

from typing import NamedTuple

import numpy as np
from numpy.lib.stride_tricks import as_strided
from scipy import fft

from pdm2learn.tof._peak import refine_peak

__all__ = ["References", "learn_references"]


class References(NamedTuple):
    """Reference pulses of one modality along its arrival times."""

    arrivals: np.ndarray  # (n_references,) mean first-pass arrival, samples
    pulses: np.ndarray  # (n_references, length), unit norm, arrival at centre
    centre: float  # the arrival's position in each pulse, samples
    period: float  # carrier period, samples
    # Index offsets used on every call, made once (a single shot's search costs
    # little more than the fixed cost of its numpy calls):
    reach: int  # lags searched either side of the first pass's
    span: np.ndarray  # sample offsets of the searched segment
    window_shape: tuple  # (2 reach + 1, length): every lag's window
    away: np.ndarray  # lag offsets one period before and after, ± one lag
    three: np.ndarray  # -1, 0, 1: the three lags of the sub-sample fit

    @classmethod
    def build(cls, arrivals, pulses, centre, period) -> "References":
        reach = int(np.ceil(1.5 * period))
        p = round(period)
        return cls(
            arrivals,
            pulses,
            centre,
            period,
            reach,
            span=np.arange(2 * reach + pulses.shape[1]),
            window_shape=(2 * reach + 1, pulses.shape[1]),
            away=np.array([-p - 1, -p, -p + 1, p - 1, p, p + 1]),
            three=np.array([-1, 0, 1]),
        )

    def refine(self, waveforms, arrival, subsample) -> tuple[np.ndarray, ...]:
        """Second-pass arrivals (samples), normalised correlations and margins.

        The local reference matches the pulse's own shape, so its correlation
        peaks highest on the pulse's own carrier cycle: the search covers the
        first pass's cycle and one cycle either side, and keeps the highest.

        Parameters
        ----------
        waveforms : ndarray of shape (n, n_timepoints)
        arrival : ndarray of shape (n,)
            First-pass arrival in samples from the record start (``NaN``:
            none; returned as is).
        subsample : str

        Returns
        -------
        arrival, quality, margin, peak : ndarray of shape (n,)
            Refined arrival in samples; the correlation with the local
            reference normalised by the pulse energy; how clearly the chosen
            cycle beats the best one a cycle away (``1 - neighbour / chosen``,
            in [0, 1]); and the correlation at the peak, in the waveform's
            units (for the SNR). ``NaN`` where the first pass found nothing or
            the search leaves the record.
        """
        n, n_times = waveforms.shape
        last = 2 * self.reach
        # Start of the search when the pulse is where the first pass put it.
        # Every shot is computed (a shot whose search would leave the record,
        # or that has no first-pass arrival, searches from 0 and is NaN'd at
        # the end): one path, without the masked copies a per-shot call pays
        # for in fixed costs.
        first = np.rint(arrival - (self.centre + self.reach))
        valid = (first >= 0) & (first + self.span[-1] < n_times)  # NaN: False
        start = np.where(valid, first, 0).astype(np.intp)
        column = np.arange(n)[:, None]
        segment = waveforms[column, start[:, None] + self.span]
        # Every lag's window as a strided view of the segment: no copy (a
        # gathered copy of them all costs more than the correlation itself).
        step_row, step = segment.strides
        windows = as_strided(
            segment,
            shape=(n, *self.window_shape),
            strides=(step_row, step, step),
            writeable=False,
        )
        nearest = np.abs(arrival[:, None] - self.arrivals).argmin(axis=1)
        carrier = np.einsum("mkl,ml->mk", windows, self.pulses[nearest])
        best = np.minimum(np.maximum(carrier.argmax(axis=1), 1), last - 1)
        left, centre, right = carrier[column, best[:, None] + self.three].T
        offset = refine_peak(left, centre, right, subsample)
        chosen = windows[column[:, 0], best]
        energy = np.einsum("ml,ml->m", chosen, chosen)
        away = best[:, None] + self.away
        np.minimum(np.maximum(away, 0, out=away), last, out=away)
        neighbour = np.maximum(carrier[column, away].max(axis=1), 0.0)
        # Where the peak is not positive the shot is noise: NaN quality and
        # margin (and the division warnings they would raise) are avoided by
        # dividing by 1 there and NaN'ing after.
        positive = valid & (centre > 0)
        safe = np.where(positive, centre, 1.0)
        quality = centre / np.sqrt(np.where(energy > 0, energy, 1.0))
        margin = np.minimum(np.maximum(1.0 - neighbour / safe, 0.0), 1.0)
        margin[~positive] = 0.0
        out = np.stack(
            [start + best + offset + self.centre, quality, margin, centre]
        )
        out[:, ~valid] = np.nan
        return tuple(out)


def learn_references(
    waveforms, arrival, distance, n_references, length, period
) -> "References | None":
    """Average aligned training pulses into references along the range.

    Parameters
    ----------
    waveforms : ndarray of shape (n, n_timepoints)
        Band-passed training waveforms.
    arrival : ndarray of shape (n,)
        First-pass arrival of each shot in samples (``NaN``: not used).
    distance : ndarray of shape (n,)
        Training distances in mm: the stretches hold equal numbers of them.
    n_references : int
    length : int
        Samples per reference.
    period : float
        Carrier period in samples (sets the second pass's search).

    Returns
    -------
    references : References or None
        ``None`` when fewer distances than references have a pulse.
    """
    found = np.isfinite(arrival)
    levels = np.unique(distance[found])
    if levels.size < max(n_references, 2):
        return None
    n_times = waveforms.shape[1]
    position = (length - 1) // 2  # of the arrival in every reference
    f = fft.rfftfreq(n_times)
    arrivals, pulses = [], []
    for stretch in np.array_split(levels, n_references):
        chosen = np.flatnonzero(found & np.isin(distance, stretch))
        # Shift every pulse so that its arrival lands on sample `anchor`.
        anchor = int(np.rint(np.median(arrival[chosen])))
        shift = anchor - arrival[chosen]
        spectra = fft.rfft(waveforms[chosen], axis=1)
        aligned = fft.irfft(spectra * np.exp(-2j * np.pi * f * shift[:, None]), n_times)
        lo = anchor - position
        if lo < 0 or lo + length > n_times:
            return None
        pulse = aligned[:, lo : lo + length].mean(axis=0)
        norm = np.linalg.norm(pulse)
        if norm == 0:
            return None
        arrivals.append(float(np.mean(arrival[chosen])))
        pulses.append(pulse / norm)
    return References.build(
        np.asarray(arrivals), np.asarray(pulses), float(position), float(period)
    )
