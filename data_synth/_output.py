"""Writing synthetic samples: any format ``brdffit.save`` knows, MERL tables included.

``brdffit.save`` writes :class:`brdffit.Samples` as ``.csv`` or ``.npz``; a MERL
``.binary`` file is a full grid, so samples taken at MERL cell centres (the
:func:`data_synth.merl_grid` geometry) are first put into their cells by
:func:`merl_table`.
"""

from __future__ import annotations

import os

import numpy as np

import brdffit

from . import _batch


def merl_table(samples: brdffit.Samples) -> np.ndarray:
    """The ``(3, 90, 90, 180)`` MERL table in sr^-1 of samples taken at MERL cell centres.

    Cells without a sample (below the horizon, removed by a cut-off, skipped by a
    ``stride``) are marked invalid, stored as ``-1`` like MERL's own unmeasured cells.
    A noise floor can push a measured value below 0; a MERL reader then masks that
    cell too, as it would in a real file.

    Raises:
        ValueError: the samples are not RGB, not at cell centres, or repeat a cell.
    """
    if samples.n_channels != 3:
        raise ValueError(
            f"`merl_table(samples)`: a MERL table holds r, g, b; got channels {samples.channels}."
        )
    wi = np.asarray(samples.wi, np.float64)
    wo = np.asarray(samples.wo, np.float64)
    index = _batch.call(brdffit.merl.dirs_to_index, wi, wo, pad_value=(0.0, 0.0, 1.0))
    index = index.astype(np.int64)
    th, td, pd = brdffit.merl.cell_centre_angles(index)
    centres = _batch.call(brdffit.half_diff_to_dirs, th, np.zeros_like(th), td, pd)
    centre_wi, centre_wo = centres
    off = np.maximum(np.abs(wi - centre_wi).max(axis=1), np.abs(wo - centre_wo).max(axis=1))
    if np.any(off > 1e-6):
        k = int(np.argmax(off))
        raise ValueError(
            f"`merl_table(samples)`: sample {k} is not at a MERL cell centre (off by "
            f"{off[k]:.2g}); synthesise on data_synth.merl_grid() to write .binary files."
        )
    if np.unique(index).size != index.size:
        raise ValueError("`merl_table(samples)`: some MERL cells hold more than one sample.")
    scale = np.asarray(brdffit.merl.MERL_SCALE)[:, None]
    table = np.repeat(brdffit.merl.MERL_INVALID * scale, brdffit.merl.MERL_CELLS, axis=1)
    table[:, index] = np.asarray(samples.values, np.float64).T
    return table.reshape((3,) + brdffit.merl.MERL_SHAPE)


def save(samples: brdffit.Samples, path: str | os.PathLike) -> None:
    """Write samples with ``brdffit.save``; ``.binary`` goes through :func:`merl_table`."""
    if os.fspath(path).lower().endswith(".binary"):
        brdffit.save(merl_table(samples), path)
    else:
        brdffit.save(samples, path)
