"""``planarlines bench --case table3``: the rest of Table 3 (Sec. 6.3) — P+90° of the
designer-style roofs and of the L-plan at ~2,000 vertices, PP+F and P+PQ+F of the vaults on
their walls, each route with its own figures and the project's targets."""

from __future__ import annotations

import time

from app.cli.bench_common import runs_record


def table3_case(desc: str) -> dict:
    """P+90°, PP+F and P+PQ+F (Sec. 6.3, Table 3) on designer-style inputs: time, size and
    each route's own figures (the project's targets: P+90° midlines mean ≤ 0.5°, max ≤ 2°; PP+F
    and P+PQ+F equilibrium, δ_P (and δ_f) ≤ 1e-3; each under 60 s at 2k vertices)."""
    import dataclasses

    from resources.designs import designs, funicular_designs
    from solver.funicular.pipeline import FunicularOptions, pf_remesh
    from solver.pq.pipeline import ORTHOGONAL_WEIGHTS, PlaneSpec, RationalizeOptions, rationalize

    rows = []
    p90 = RationalizeOptions(
        planes=PlaneSpec(auto=12), weights=ORTHOGONAL_WEIGHTS, faces="orthogonal"
    )
    runs = [(key, s, p90) for key, s in designs().items()]
    runs.append(
        (
            "l_plan ~2k",
            designs()["l_plan"],
            dataclasses.replace(p90, planes=PlaneSpec(auto=48), edge_length=0.35),
        )
    )
    for key, surface, opts in runs:
        t = time.perf_counter()
        rep = rationalize(surface, opts).report
        mid = rep["midline_deviation_deg"]
        rows.append(
            {
                "route": "P+90°",
                "design": key,
                "seconds": time.perf_counter() - t,
                "V": rep["V"],
                "status": rep["status"],
                "midline_mean_deg": mid["mean"],
                "midline_max_deg": mid["max"],
                "delta_P_max": rep["delta_P_constrained_max"],
                "distance_mean": rep["distance_mean_over_diagonal"],
                "flipped": rep["flipped_faces"],
                "meets": rep["meets_tolerances"],
            }
        )
    vaults = funicular_designs()
    for route, key, planes in (
        *(("PP+F", k, 12) for k in vaults),
        ("PP+F", "l_plan", 36),
        ("PP+F", "courtyard", 24),
        ("PP+F", "ellipse", 50),
        ("PP+F", "l_plan", 60),
        *(("P+PQ+F", k, 12) for k in vaults),
        ("P+PQ+F", "l_plan", 24),
        ("P+PQ+F", "courtyard", 20),
        ("P+PQ+F", "ellipse", 42),  # 2,006 vertices: the 60 s target at 2k
    ):
        surface, w, walls, loads = vaults[key]
        opts = FunicularOptions(
            area_load=1.0, planes=PlaneSpec(auto=planes), pp=route == "PP+F", pq=route != "PP+F"
        )
        t = time.perf_counter()
        rep = pf_remesh(surface, w, walls, loads=loads, options=opts).report
        pp = rep.get("pp")
        rows.append(
            {
                "route": route,
                "design": f"{key} vault, {planes} planes",
                "seconds": time.perf_counter() - t,
                "V": rep["V"],
                "status": rep["status"],
                "equilibrium": rep["equilibrium_max_over_mean_load"],
                "delta_P_max": max(pp["delta_P_max"].values()) if pp else rep["delta_P_max"],
                "delta_f_max": None if pp else rep["delta_f_max"],
                "distance_mean": rep["distance_mean_over_diagonal"],
                "v_planes": pp["v_planes"] if pp else None,
                "pp_route": pp["route"] if pp else None,
                "closeness_scale": rep.get("closeness_scale"),
                # cut to the walls or whole quads inside them (P+PQ+F on the curved net)
                "trimmed": bool(rep["boundary"].get("trimmed")),
                "area_ratio": rep["boundary"].get("area_ratio"),
                # the project's targets (1e-3; P+PQ+F within 2 % of the design)
                "meets": pp["meets_targets"]
                if pp
                else bool(
                    max(rep["equilibrium_max_over_mean_load"], rep["delta_P_max"]) <= 1e-3
                    and max(rep["delta_f_max"], rep["delta_f_polygons_max"]) <= 1e-3
                    and rep["distance_mean_over_diagonal"] <= 0.02
                    # the mesh covers the design (its area within 2 %, as for P+PQ and P+F)
                    and abs(rep["boundary"].get("area_ratio", 1.0) - 1.0) <= 0.02
                    # and no panel folds back in plan
                    and rep["boundary"].get("flipped_faces", 0) == 0
                ),
                "flipped_faces": rep["boundary"].get("flipped_faces", 0),
            }
        )
    return runs_record("table3", desc, rows)


def print_table3(r: dict) -> None:
    """The rows of :func:`table3_case`, one line each."""
    print(f"{r['name']:>8}: {r['description']}  peak {r['peak_rss_mib']:.0f} MiB")
    for d in r["runs"]:
        if d["route"] == "P+90°":
            fig = (
                f"midlines mean {d['midline_mean_deg']:.1e}° max {d['midline_max_deg']:.1e}° "
                f"(targets 0.5°, 2°), delta_P {d['delta_P_max']:.1e}, {d['flipped']} flipped"
            )
        else:
            fig = f"equilibrium {d['equilibrium']:.1e}, delta_P {d['delta_P_max']:.1e}" + (
                f", delta_f {d['delta_f_max']:.1e}, closeness x{d['closeness_scale']:g}"
                + (
                    (", cut to the walls" if d.get("trimmed") else ", whole quads inside the walls")
                    + (
                        f" ({100 * d['area_ratio']:.1f} % of the area)"
                        if d.get("area_ratio") is not None
                        else ""
                    )
                    + f", {d.get('flipped_faces', 0)} turned over"
                )
                if d["delta_f_max"] is not None
                else f", V planes {d['v_planes']}, {d.get('pp_route')}"
            )
        print(
            f"          {d['route']:>6} {d['design']:>24}: V={d['V']}, {d['seconds']:.1f} s "
            f"(target < 60 s at 2k V), {fig}, mean distance {100 * d['distance_mean']:.2f} %"
            f", {d['status']}{', targets met' if d['meets'] else ', misses a target'}"
        )
