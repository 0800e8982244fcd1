"""``planarlines shading``: the shadows a result's planar beams cast on the ground (Sec. 6.1).

::

    planarlines shading RESULT_DIR (--sun DX DY DZ [--sun ...] | --latitude L --day D
                        --hours H0 H1 N) [--beam-height H] [--panels opaque|clear]
                        [--beams planar|all] [--resolution R] --out DIR

The paper's Fig. 22: planes of the planar polylines parallel to the sunlight let it through
the support structure, planes across it shade the ground.  The command reads a result folder
(``mesh.obj``, ``polylines.json``, ``report.json`` of any optimising command), builds a beam
per planar polyline (:func:`solver.fabrication.beams.build_beams`; ``--beams all`` also gives
the polylines without a plane a beam in their best-fit plane), projects the beam strips — and
with ``--panels opaque`` the faces too — along the sunlight onto the ground plane z = the
mesh's lowest z, and measures the share of the ground under the roof (its top view) that stays
lit (:mod:`solver.fabrication.shading`).  Beam points below that plane (boundary beams hanging
past the supports) are lifted onto it.

The sun is given as directions from the ground to the sun in the frame x = east, y = north,
z = up (``--sun``, repeatable), or by a place and a day: latitude in degrees, day of the year
and N local solar times from H0 to H1 hours (12 = solar noon).

Outputs in ``--out DIR``: ``shading.png`` (a strip of top views, one per sun position) and
``shading.json``::

    {"sun": [[x, y, z], ...], "times": [h, ...] | null, "light_fraction": [f, ...],
     "elevation_deg": [...], "azimuth_deg": [...], "beam_height": H, "beams": "planar",
     "n_beams": B, "panels": "clear", "resolution": R, "ground_z": z,
     "footprint_area": A, "seconds": t}

``footprint_area`` is the area of the roof's top view as rasterised (cells × cell area), the
area the fractions refer to.  Exit codes: 0 success, 2 bad input (a sun below the horizon,
bad numbers, a missing or broken result folder), 1 internal failure.
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np

from app.cli.args import positive_number
from solver.core.errors import InputError

__all__ = ["add_shading", "cmd_shading", "run_shading"]

MAX_RESOLUTION = 5000  # 25 M cells: past this a picture of the ground says nothing more


def add_shading(sub) -> None:
    p = sub.add_parser(
        "shading",
        help="shadows of a result's planar beams on the ground during a day (Sec. 6.1, Fig. 22)",
    )
    p.add_argument("result", help="a result folder (mesh.obj, polylines.json, report.json)")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument(
        "--sun",
        nargs=3,
        type=float,
        action="append",
        metavar=("DX", "DY", "DZ"),
        help="a direction to the sun (x east, y north, z up; DZ > 0); repeat for more",
    )
    g.add_argument("--latitude", type=float, metavar="L", help="latitude in degrees (north > 0)")
    p.add_argument(
        "--day", type=float, metavar="D", help="day of the year, 1..366 (with --latitude)"
    )
    p.add_argument(
        "--hours",
        nargs=3,
        metavar=("H0", "H1", "N"),
        help="N local solar times from H0 to H1 hours, 12 = solar noon (with --latitude)",
    )
    p.add_argument(
        "--beam-height",
        type=positive_number,
        metavar="H",
        help="height of the beam strips (default: 2 %% of the mesh's bounding-box diagonal)",
    )
    p.add_argument(
        "--panels",
        choices=["clear", "opaque"],
        default="clear",
        help="clear panels let the light through, opaque ones cast shadows too (default clear)",
    )
    p.add_argument(
        "--beams",
        choices=["planar", "all"],
        default="planar",
        help="beams of the planar polylines only (the support structure, default) or of all",
    )
    p.add_argument(
        "--resolution",
        type=int,
        default=400,
        metavar="R",
        help="cells across the larger side of the roof's top view (default 400)",
    )
    p.add_argument("--out", required=True, help="folder for shading.png and shading.json")
    p.add_argument("--force", action="store_true", help="write into a folder holding other files")


def _hours(text: list[str]) -> np.ndarray:
    try:
        h0, h1 = float(text[0]), float(text[1])
    except ValueError:
        raise InputError(
            f"--hours: H0 and H1 must be numbers, got {text[0]!r} {text[1]!r}"
        ) from None
    try:
        count = int(text[2])
    except ValueError:
        raise InputError(f"--hours: N must be a whole number, got {text[2]!r}") from None
    if not (math.isfinite(h0) and math.isfinite(h1)):
        raise InputError("--hours: H0 and H1 must be finite")
    if count < 1:
        raise InputError(f"--hours: N must be at least 1, got {count}")
    return np.linspace(h0, h1, count)


def _clock(hours: float) -> str:
    minutes = int(round(hours * 60.0))
    return f"{minutes // 60:02d}:{minutes % 60:02d}"


def run_shading(result, *, out, force=False, **options) -> dict:
    """The shading study as a function: ``shading.png`` and ``shading.json`` in the folder
    ``out`` (written through :func:`app.io.results.result_folder`), ``options`` those of
    :func:`_shading`; returns the ``shading.json`` document."""
    from app.io.results import result_folder

    with result_folder(out, command="shading", force=force, inputs=(result,)) as folder:
        return _shading(result, out=folder, shown=out, **options)


def _shading(
    result,
    *,
    out,
    shown,
    suns=None,
    latitude=None,
    day=None,
    times=None,
    beam_height=None,
    panels="clear",
    beams="planar",
    resolution=400,
    quiet=False,
) -> dict:
    """Run the shading study; returns the ``shading.json`` document (see the module).

    The sun is ``suns`` (k, 3) directions, or ``latitude``, ``day`` and ``times`` (local solar
    hours).
    """
    from app.io.atomic import replacing
    from app.io.result_folder import load_result
    from app.io.results import write_json
    from app.scene.shading_figure import shading_strip
    from solver.fabrication.beams import build_beams, default_beam_height
    from solver.fabrication.shading import (
        GroundGrid,
        elevation_azimuth,
        lit_fraction,
        pad_polygons,
        rasterize,
        shadow_polygons,
        sun_directions,
    )

    t0 = time.perf_counter()
    if isinstance(resolution, bool) or not 1 <= int(resolution) <= MAX_RESOLUTION:
        raise InputError(
            f"--resolution {resolution}: must be a whole number in 1..{MAX_RESOLUTION}"
        )
    if panels not in ("clear", "opaque"):
        raise InputError(f"--panels {panels!r}: must be clear or opaque")
    if beams not in ("planar", "all"):
        raise InputError(f"--beams {beams!r}: must be planar or all")
    if beam_height is not None and not (math.isfinite(beam_height) and beam_height > 0):
        raise InputError(f"--beam-height {beam_height}: must be a positive number")

    if suns is not None:
        times = None
        sun = np.asarray(suns, np.float64).reshape(-1, 3)
        norm = np.linalg.norm(sun, axis=1)
        for k, (s, length) in enumerate(zip(sun, norm, strict=True)):
            if not (np.isfinite(s).all() and length > 0):
                raise InputError(f"--sun {k + 1}: must be three finite numbers, not all zero")
            if not s[2] > 0:
                raise InputError(
                    f"--sun {k + 1} ({s[0]:g}, {s[1]:g}, {s[2]:g}): points at or below the "
                    "horizon; DZ must be > 0 (z is up)"
                )
        sun = sun / norm[:, None]
    else:
        if latitude is None or day is None or times is None:
            raise InputError("--latitude needs --day D and --hours H0 H1 N")
        times = np.atleast_1d(np.asarray(times, np.float64))
        sun = sun_directions(latitude, day, times)

    folder = load_result(result)
    vertices, faces = folder.vertices, folder.faces
    height = float(beam_height) if beam_height is not None else default_beam_height(folder.diagonal)
    chosen = [pl for pl in folder.polylines if beams == "all" or pl.normal is not None]
    structure = build_beams(vertices, faces, chosen, height=height)
    ground_z = float(vertices[:, 2].min())
    if structure:
        points = np.vstack([b.strip_points for b in structure])
        starts = np.cumsum([0] + [len(b.strip_points) for b in structure[:-1]])
        quads = np.vstack([b.strip_quads + s for b, s in zip(structure, starts, strict=True)])
        points[:, 2] = np.maximum(points[:, 2], ground_z)
    else:
        points, quads = np.zeros((0, 3)), np.zeros((0, 4), np.int64)
    face_index = pad_polygons([np.asarray(f, np.int64) for f in faces])
    footprint_polygons = vertices[face_index][..., :2]
    grid = GroundGrid.around(footprint_polygons, resolution=int(resolution))
    footprint = rasterize(footprint_polygons, grid)

    masks, fractions = [], []
    for s in sun:
        shadow = rasterize(shadow_polygons(points, quads, s, ground_z=ground_z), grid)
        if panels == "opaque":
            shadow |= rasterize(shadow_polygons(vertices, face_index, s, ground_z=ground_z), grid)
        masks.append((shadow, grid.extent))
        fractions.append(lit_fraction(shadow, footprint))
    elevation, azimuth = elevation_azimuth(sun)
    if times is not None:
        titles = [
            f"{_clock(t)} solar time\nelevation {e:.0f}°, azimuth {a:.0f}°"
            for t, e, a in zip(times, elevation, azimuth, strict=True)
        ]
    else:
        titles = [
            f"sun ({s[0]:.2f}, {s[1]:.2f}, {s[2]:.2f})\nelevation {e:.0f}°, azimuth {a:.0f}°"
            for s, e, a in zip(sun, elevation, azimuth, strict=True)
        ]
    with replacing(out / "shading.png") as tmp:
        shading_strip(masks, footprint, titles, tmp)
    doc = {
        "sun": sun.tolist(),
        "times": None if times is None else [float(t) for t in times],
        "light_fraction": fractions,
        "elevation_deg": elevation.tolist(),
        "azimuth_deg": azimuth.tolist(),
        "beam_height": height,
        "beams": beams,
        "n_beams": len(structure),
        "panels": panels,
        "resolution": int(resolution),
        "ground_z": ground_z,
        "footprint_area": float(np.count_nonzero(footprint) * grid.cell_area),
        "seconds": time.perf_counter() - t0,
    }
    write_json(out / "shading.json", doc)
    if not structure and not quiet:
        print(
            "planarlines: warning: the result has no planar polylines, so no beams; "
            "try --beams all",
            file=sys.stderr,
        )
    if not quiet:
        print(
            f"shading: {len(structure)} beams of height {height:.3g}, {len(sun)} sun positions, "
            f"light fraction {min(fractions):.2f}–{max(fractions):.2f}; results in {shown}/"
        )
    return doc


def cmd_shading(args: argparse.Namespace) -> int:
    if args.latitude is None and (args.day is not None or args.hours is not None):
        raise InputError("--day and --hours go with --latitude, not with --sun")
    run_shading(
        args.result,
        out=args.out,
        force=args.force,
        suns=args.sun,
        latitude=args.latitude,
        day=args.day,
        times=None if args.hours is None else _hours(args.hours),
        beam_height=args.beam_height,
        panels=args.panels,
        beams=args.beams,
        resolution=args.resolution,
    )
    return 0
