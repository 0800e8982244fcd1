"""The shading strip: top views of the ground under a roof at several sun positions, like the
paper's Fig. 22(a–c) (Sec. 6.1) — lit ground light, shadow dark, outside the roof dimmed.

matplotlib with the Agg backend, as :mod:`app.io.figures`; the masks come from
:mod:`solver.fabrication.shading`.  No Qt.
"""

from __future__ import annotations

import numpy as np

__all__ = ["shading_strip"]

# lit and shadowed ground, under the roof and outside it (dimmed towards grey)
_LIT = np.array([0.99, 0.93, 0.74])
_SHADOW = np.array([0.20, 0.22, 0.30])
_LIT_OUTSIDE = np.array([0.85, 0.85, 0.84])
_SHADOW_OUTSIDE = np.array([0.60, 0.61, 0.64])


def _picture(shadow: np.ndarray, footprint: np.ndarray) -> np.ndarray:
    """RGB (ny, nx, 3) of one top view from the two masks."""
    rgb = np.empty((*shadow.shape, 3))
    rgb[footprint & ~shadow] = _LIT
    rgb[footprint & shadow] = _SHADOW
    rgb[~footprint & ~shadow] = _LIT_OUTSIDE
    rgb[~footprint & shadow] = _SHADOW_OUTSIDE
    return rgb


def shading_strip(masks_and_extents, footprint_mask, titles, path) -> list[float]:
    """Write a horizontal strip of top views, one per sun position, to ``path`` (PNG).

    Parameters
    ----------
    masks_and_extents : sequence of (mask (ny, nx) bool, extent)
        The shadow on the ground per sun position and its (x_min, x_max, y_min, y_max)
        (:func:`solver.fabrication.shading.shadow_mask`); x is east, y north.
    footprint_mask : (ny, nx) bool, or the (mask, extent) pair of
        :func:`solver.fabrication.shading.footprint_mask`
        The ground under the roof, on the same grid.
    titles : sequence of str
        One title per picture (the time, the sun's elevation and azimuth, or its direction).
    path : path-like
        The PNG to write.

    Returns
    -------
    list of float
        The lit fraction of the ground under the roof in each picture (also in its caption).
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    pictures = list(masks_and_extents)
    titles = list(titles)
    if not pictures:
        raise ValueError("shading_strip: no sun positions")
    if len(titles) != len(pictures):
        raise ValueError(f"shading_strip: {len(pictures)} pictures but {len(titles)} titles")
    if isinstance(footprint_mask, tuple):
        footprint_mask = footprint_mask[0]
    footprint = np.asarray(footprint_mask, bool)
    total = int(np.count_nonzero(footprint))
    if total == 0:
        raise ValueError("shading_strip: the footprint covers no cell")

    n = len(pictures)
    ny, nx = footprint.shape
    width = 3.4 * n
    height = 3.4 * ny / nx + 1.3
    fig, axes = plt.subplots(1, n, figsize=(width, height), dpi=110, squeeze=False)
    fractions = []
    for k, (ax, (mask, extent), title) in enumerate(zip(axes[0], pictures, titles, strict=True)):
        shadow = np.asarray(mask, bool)
        if shadow.shape != footprint.shape:
            raise ValueError(
                f"shading_strip: picture {k} is {shadow.shape}, the footprint {footprint.shape}"
            )
        lit = np.count_nonzero(footprint & ~shadow) / total
        fractions.append(float(lit))
        ax.imshow(
            _picture(shadow, footprint),
            origin="lower",
            extent=tuple(extent),
            interpolation="nearest",
        )
        # the roof's outline, so the dimmed ground outside reads as outside
        ax.contour(
            footprint.astype(float),
            levels=[0.5],
            colors="#7a5a12",
            linewidths=0.6,
            origin="lower",
            extent=tuple(extent),
        )
        ax.set_aspect("equal")
        ax.set_title(title, fontsize=9)
        ax.set_xlabel(f"lit: {100 * lit:.1f} % of the ground under the roof", fontsize=9)
        ax.tick_params(labelsize=7)
        if k == 0:
            ax.set_ylabel("north [m]", fontsize=8)
    fig.legend(
        handles=[
            Patch(facecolor=_LIT, edgecolor="0.5", label="lit"),
            Patch(facecolor=_SHADOW, edgecolor="0.5", label="shadow"),
            Patch(facecolor=_LIT_OUTSIDE, edgecolor="0.5", label="outside the roof"),
        ],
        loc="lower center",
        ncol=3,
        fontsize=8,
        frameon=False,
    )
    fig.suptitle("shadows of the support structure on the ground (top view, x east)", fontsize=10)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    fig.savefig(path)
    plt.close(fig)
    return fractions
