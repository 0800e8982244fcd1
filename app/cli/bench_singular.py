"""``planarlines bench --case singular``: P+PQ around a singular vertex (solver.pq.sectors) on
the lilium example and on the monkey saddle and the gaussian hill of resources.designs, and
around two singular vertices (solver.pq.chain) on the twin saddles (found) and the twin hills
(given, as --singularity twice), with
the targets of the sector route: δ_f and δ_P ≤ 1e-3 (every planar piece), mean distance
≤ 0.5 % of the diagonal, the mesh's area within 5 % of the design's, more than 100 quads,
under 60 s each."""

from __future__ import annotations

import time

import numpy as np

from app.cli.bench_common import runs_record


def singular_case(desc: str) -> dict:
    from app.io.surfaces import load_surface
    from resources import example_path
    from resources.designs import TWIN_CENTRES, singular_designs, twin_designs
    from solver.pq.pipeline import PlaneSpec, RationalizeOptions, rationalize
    from solver.pq.sectors import SectorSpec

    designs = {"lilium": load_surface(example_path("lilium")), **singular_designs()}
    twins = twin_designs()
    runs = [(name, surface, k, None) for name, surface in designs.items() for k in (12, 16)]
    runs += [("twin saddles", twins["twin saddles"], 16, None)]
    given = SectorSpec(centres=TWIN_CENTRES)
    runs += [("twin hills", twins["twin hills"], k, given) for k in (12, 16)]
    rows = []
    for name, surface, k, spec in runs:
        t = time.perf_counter()
        res = rationalize(surface, RationalizeOptions(planes=PlaneSpec(auto=k), sectors=spec))
        seconds = time.perf_counter() - t
        rep = res.report
        sec = rep["sectors"]
        if sec["kind"] == "chain":
            layout = "chain of valence " + "/".join(str(x) for x in sec["valences"])
        else:
            layout = f"{sec['kind']} of valence {sec['valence']}"
        mesh = res.optimized.mesh
        delta_f = max(rep["delta_f_max"], rep.get("delta_f_polygons_max") or 0.0)
        area = rep["boundary"]["area_ratio"]
        rows.append(
            {
                "design": name,
                "auto": k,
                "seconds": seconds,
                "layout": layout + (" (given)" if spec is not None else ""),
                "tried": len(sec["tried"]),
                "quads": mesh.n_faces,
                "polygons": mesh.n_polygons,
                "delta_f_max": delta_f,
                "delta_P_max": rep["delta_P_constrained_max"],
                "distance_mean": rep["distance_mean_over_diagonal"],
                "area_ratio": area,
                "flipped": rep["flipped_faces"],
                "collapsed": rep["collapsed_edges"],
                "status": rep["status"],
                "meets": bool(
                    max(delta_f, rep["delta_P_constrained_max"]) <= 1e-3
                    and rep["distance_mean_over_diagonal"] <= 5e-3
                    and abs(area - 1.0) <= 0.05
                    and mesh.n_faces > 100
                    and seconds < 60.0
                    and rep["flipped_faces"] == rep["collapsed_edges"] == 0
                ),
            }
        )
    return runs_record("singular", desc, rows)


def print_singular(r: dict) -> None:
    print(f"{r['name']:>8}: {r['description']}  peak {r['peak_rss_mib']:.0f} MiB")
    for d in r["runs"]:
        print(
            f"          {d['design']:>12} --auto {d['auto']}: {d['layout']} ({d['tried']} "
            f"layout{'s' if d['tried'] > 1 else ''} tried), {d['quads']} quads + "
            f"{d['polygons']} polygons, {d['seconds']:.1f} s, delta_f {d['delta_f_max']:.1e}, "
            f"delta_P {d['delta_P_max']:.1e}, mean distance {100 * d['distance_mean']:.2f} %, "
            f"area {100 * d['area_ratio']:.1f} %, {d['flipped']} flipped, {d['collapsed']} "
            f"collapsed, {d['status']}{', targets met' if d['meets'] else ', misses a target'}"
        )
    seconds = np.array([d["seconds"] for d in r["runs"]])
    print(f"          median {np.median(seconds):.1f} s, max {seconds.max():.1f} s")
