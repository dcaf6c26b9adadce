"""Averaging of repeated shots at one pose."""

import numpy as np
from sklearn.utils import check_array

__all__ = ["average_shots"]


def average_shots(waveforms, groups) -> tuple:
    """Average the waveforms that share a group label (e.g. a stage position).

    Averaging N shots of uncorrelated noise lowers its standard deviation by √N.
    This changes the number of rows, so it is a function applied before a
    pipeline rather than a pipeline step.

    Parameters
    ----------
    waveforms : array-like of shape (n_shots, n_timepoints)
    groups : array-like of shape (n_shots,)
        Label of the acquisition each shot belongs to (any sortable values).

    Returns
    -------
    averaged : ndarray of shape (n_groups, n_timepoints)
        Mean waveform of each group, in the order of ``labels``.
    labels : ndarray of shape (n_groups,)
        The sorted unique group labels.
    counts : ndarray of shape (n_groups,)
        Shots averaged in each group.

    Examples
    --------
    >>> import numpy as np
    >>> from pdm2learn.preprocessing import average_shots
    >>> X = np.array([[0.0, 2.0], [2.0, 4.0], [5.0, 5.0]])
    >>> average_shots(X, [1, 1, 2])[0]
    array([[1., 3.],
           [5., 5.]])
    """
    waveforms = check_array(waveforms, dtype=[np.float64, np.float32])
    groups = np.asarray(groups)
    if groups.shape != (waveforms.shape[0],):
        raise ValueError(
            f"groups must have one label per waveform: got {groups.shape} labels for "
            f"{waveforms.shape[0]} waveforms."
        )
    labels, index, counts = np.unique(groups, return_inverse=True, return_counts=True)
    sums = np.zeros((labels.size, waveforms.shape[1]), dtype=waveforms.dtype)
    np.add.at(sums, index, waveforms)
    return sums / counts[:, None], labels, counts
