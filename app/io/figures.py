"""Static figures for headless runs: the quality heatmap (matplotlib, Agg) and 3D screenshots
(pyvista off-screen), built with the same scene functions as the window."""

from __future__ import annotations

import numpy as np

from app.io.atomic import replacing


def save_heatmap_png(
    path,
    d,
    theta,
    values,
    *,
    family_d=None,
    family_theta=None,
    picks=None,
    title="quality f(U) of vertical planes",
) -> None:
    """The (d, θ) map in degrees (grey where a plane misses the surface), planes marked."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 5.5), dpi=110)
    vals = np.degrees(np.asarray(values, float))
    cmap = plt.get_cmap("viridis").with_extremes(bad="#c8c8c8")
    th = np.degrees(np.asarray(theta, float))
    dd = np.asarray(d, float)
    im = ax.imshow(
        np.ma.masked_invalid(vals),
        origin="lower",
        aspect="auto",
        cmap=cmap,
        vmin=0,
        vmax=90,
        extent=[dd[0], dd[-1], th[0], th[-1] + (th[1] - th[0] if th.size > 1 else 1)],
    )
    cb = fig.colorbar(im, ax=ax)
    cb.set_label("min angle α between conjugate directions [°]")
    if family_d is not None and len(family_d):
        fd = np.asarray(family_d, float)
        ft = np.degrees(np.asarray(family_theta, float))
        ax.plot(fd, ft, "o", ms=4, mfc="white", mec="black", mew=0.8, label="chosen planes")
    if picks is not None and len(picks):
        pk = np.asarray(picks, float).reshape(-1, 2)
        ax.plot(
            pk[:, 0], np.degrees(pk[:, 1]), "X", ms=9, mfc="#ff4d6d", mec="black", label="picked"
        )
    if (family_d is not None and len(family_d)) or (picks is not None and len(picks)):
        ax.legend(loc="upper right", framealpha=0.85)
    ax.set_xlabel("d [m] (signed distance to the surface's barycentre)")
    ax.set_ylabel("θ [°]")
    ax.set_title(title)
    fig.tight_layout()
    try:
        with replacing(path) as tmp:  # atomically, and never through a link at ``path``
            fig.savefig(tmp, format="png")
    finally:
        plt.close(fig)
