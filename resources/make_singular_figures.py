"""The README's pictures of P+PQ around a singular vertex (solver.pq.sectors): for the lilium
example, the monkey saddle and the gaussian hill of resources.designs, `rationalize --auto 16`
as the command runs it, shown from above (the design's outline in red, each planar piece in a
colour of its plane, the singular vertex black) beside the 3D view of ``--screenshot``.

The two roofs with two singular places (solver.pq.chain) follow: the twin saddles as
`--auto 16` runs them, the twin hills with their two vertices given (`--singularity` twice).

Run: ``python -m resources.make_singular_figures [NAME ...]`` (writes
resources/docs/singular_*.png, all of them or those named: lilium, monkey, hill, twin_saddles,
twin_hills).
"""

from __future__ import annotations

import pathlib
import tempfile

import numpy as np

HERE = pathlib.Path(__file__).parent / "docs"


def main(argv=None) -> None:
    import sys

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from app.io.surfaces import load_surface
    from app.scene.render import render_result_png
    from resources import example_path
    from resources.designs import TWIN_CENTRES, singular_designs, twin_designs
    from solver.pq.pipeline import PlaneSpec, RationalizeOptions, rationalize
    from solver.pq.sectors import SectorSpec

    HERE.mkdir(exist_ok=True)
    designs = {"lilium": load_surface(example_path("lilium")), **singular_designs()}
    designs.update({k.replace(" ", "_"): v for k, v in twin_designs().items()})
    given = {"twin_hills": SectorSpec(centres=TWIN_CENTRES)}
    names = list(argv if argv is not None else sys.argv[1:]) or list(designs)
    for name in names:
        surface = designs[name]
        res = rationalize(
            surface, RationalizeOptions(planes=PlaneSpec(auto=16), sectors=given.get(name))
        )
        rep, sec = res.report, res.report["sectors"]
        mesh, v = res.optimized.mesh, res.optimized.vertices
        fig, (top, view) = plt.subplots(1, 2, figsize=(13, 5.6), width_ratios=[1, 1.45])
        for loop in surface.boundary_loops:
            p = surface.vertices[np.r_[loop, loop[:1]]]
            top.plot(p[:, 0], p[:, 1], color="#c0392b", lw=1.6)
        e = mesh.edges
        top.plot(
            np.c_[v[e[:, 0], 0], v[e[:, 1], 0], np.full(len(e), np.nan)].ravel(),
            np.c_[v[e[:, 0], 1], v[e[:, 1], 1], np.full(len(e), np.nan)].ravel(),
            color="0.6",
            lw=0.5,
        )
        colours = plt.get_cmap("tab10")
        for k, pc in enumerate(res.planes):
            q = v[pc.vertices]
            d = q[:, :2] - q[:, :2].mean(axis=0)
            axis = np.linalg.svd(d, full_matrices=False)[2][0]
            q = q[np.argsort(d @ axis)]
            top.plot(q[:, 0], q[:, 1], color=colours(k % 10), lw=1.5)
        for s in sec["singularities"]:
            if s["centre"]:
                top.plot(*s["position"][:2], "ko", ms=6)
        top.set_aspect("equal")
        top.set_xlabel("x [m]")
        top.set_ylabel("y [m]")
        if sec["kind"] == "pencil":
            kind = f"pencil of {sec['meridian_planes']} meridian planes"
        elif sec["kind"] == "chain":
            vals = "/".join(str(x) for x in sec["valences"])
            kind = f"{len(sec['regions'])} regions around 2 vertices (valence {vals})"
        else:
            kind = f"{sec['valence']} sectors"
        top.set_title(f"{name}: {kind}, top view", fontsize=11)
        with tempfile.TemporaryDirectory() as tmp:
            shot = pathlib.Path(tmp) / "shot.png"
            render_result_png(shot, surface=surface, result=res, window_size=(1000, 700))
            view.imshow(plt.imread(shot))
        view.set_axis_off()
        view.set_title(
            f"{mesh.n_faces} quads + {mesh.n_polygons} boundary polygons, δ_f "
            f"{max(rep['delta_f_max'], rep.get('delta_f_polygons_max') or 0):.0e}, δ_P "
            f"{rep['delta_P_constrained_max']:.0e}, mean distance "
            f"{100 * rep['distance_mean_over_diagonal']:.2f} % of the diagonal",
            fontsize=10,
        )
        fig.tight_layout()
        fig.savefig(HERE / f"singular_{name}.png", dpi=72)
        plt.close(fig)
        print(f"wrote {HERE / f'singular_{name}.png'}")


if __name__ == "__main__":
    main()
