"""A seeded corpus of hostile inputs, run in one fresh interpreter by tests/app/test_fuzz.py.

``python tests/app/fuzz_corpus.py FOLDER SEED`` makes the files in FOLDER, runs every case and
prints one JSON line per case: its name, its kind (``cli``: a command line that must exit 2 with
one line on stderr; ``surface``: a surface file that must load or be refused with an InputError;
``project``: a project file that must load or be refused with the loader's error), the outcome
and its seconds; at the end one line with the peak memory (max RSS, KiB) of the process.  A
native crash kills the interpreter: the test then names the last case that started.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import pathlib
import resource
import struct
import sys
import time
import zipfile

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from app.cli import main  # noqa: E402
from app.io.surfaces import load_surface  # noqa: E402
from app.project.files import ProjectError, load_project, save_project  # noqa: E402
from solver.core.errors import InputError  # noqa: E402

EXAMPLE = ROOT / "resources" / "examples" / "saddle.obj"
DEEP = "[" * 100_000 + "]" * 100_000
HUGE_INT = "9" * 400


def _grid_surface(n=9):
    x, y = np.meshgrid(np.linspace(0, 8, n), np.linspace(0, 6, n))
    v = np.column_stack([x.ravel(), y.ravel(), 0.05 * (x.ravel() ** 2 - y.ravel() ** 2)])
    idx = np.arange(n * n).reshape(n, n)
    a, b, c, d = (
        idx[:-1, :-1].ravel(),
        idx[:-1, 1:].ravel(),
        idx[1:, 1:].ravel(),
        idx[1:, :-1].ravel(),
    )
    f = np.vstack([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    return v, f


def _ply_ascii(v, f, nv=None, nf=None):
    head = [
        "ply",
        "format ascii 1.0",
        f"element vertex {len(v) if nv is None else nv}",
        "property float x",
        "property float y",
        "property float z",
        f"element face {len(f) if nf is None else nf}",
        "property list uchar int vertex_indices",
        "end_header",
    ]
    body = [" ".join(f"{c:.6f}" for c in p) for p in v] + [
        "3 " + " ".join(str(i) for i in t) for t in f
    ]
    return ("\n".join(head + body) + "\n").encode()


def _ply_binary(v, f, nv=None):
    head = (
        "ply\nformat binary_little_endian 1.0\n"
        f"element vertex {len(v) if nv is None else nv}\n"
        "property float x\nproperty float y\nproperty float z\n"
        f"element face {len(f)}\nproperty list uchar int vertex_indices\nend_header\n"
    ).encode()
    body = np.asarray(v, "<f4").tobytes()
    rec = np.zeros(len(f), dtype=[("n", "u1"), ("i", "<i4", 3)])
    rec["n"], rec["i"] = 3, f
    return head + body + rec.tobytes()


def _stl_binary(v, f, count=None):
    tri = np.asarray(v, "<f4")[f]
    rec = np.zeros(len(f), dtype=[("n", "<f4", 3), ("p", "<f4", (3, 3)), ("a", "<u2")])
    rec["p"] = tri
    return b"\0" * 80 + struct.pack("<I", len(f) if count is None else count) + rec.tobytes()


def _obj(v, f):
    return (
        "\n".join(
            [f"v {a} {b} {c}" for a, b, c in v] + [f"f {i + 1} {j + 1} {k + 1}" for i, j, k in f]
        )
        + "\n"
    ).encode()


def _vtk_ascii(v, f, bad_index=False, dims=None):
    if dims is not None:
        return (
            "# vtk DataFile Version 3.0\nx\nASCII\nDATASET STRUCTURED_POINTS\n"
            f"DIMENSIONS {dims} {dims} 1\nORIGIN 0 0 0\nSPACING 1 1 1\n"
        ).encode()
    lines = ["# vtk DataFile Version 3.0", "x", "ASCII", "DATASET UNSTRUCTURED_GRID"]
    lines.append(f"POINTS {len(v)} float")
    lines += [" ".join(f"{c:.6f}" for c in p) for p in v]
    lines.append(f"CELLS {len(f)} {4 * len(f)}")
    for k, t in enumerate(f):
        t = list(t)
        if bad_index and k == 3:
            t[1] = 10**6
        lines.append("3 " + " ".join(map(str, t)))
    lines.append(f"CELL_TYPES {len(f)}")
    lines += ["5"] * len(f)
    return ("\n".join(lines) + "\n").encode()


def surface_cases(folder: pathlib.Path, rng) -> list[tuple[str, pathlib.Path]]:
    """Damaged and absurd surface files: every one must load or be an InputError."""
    v, f = _grid_surface()
    cases = []

    def add(name, data: bytes):
        p = folder / name
        p.write_bytes(data)
        cases.append((name, p))

    good = {
        ".ply": _ply_binary(v, f),
        ".stl": _stl_binary(v, f),
        ".obj": _obj(v, f),
        ".vtk": _vtk_ascii(v, f),
    }
    add("ply_1e9.ply", _ply_ascii(v, f, nv=10**9))
    add("ply_4e9.ply", _ply_binary(v, f, nv=4 * 10**9))
    add("ply_neg.ply", _ply_ascii(v, f, nv=-5))
    add("ply_faces_1e12.ply", _ply_ascii(v, f, nf=10**12))
    add("stl_count.stl", _stl_binary(v, f, count=10**9))
    add("vtk_bad_index.vtk", _vtk_ascii(v, f, bad_index=True))
    add("vtk_huge_dims.vtk", _vtk_ascii(v, f, dims=100_000))
    add("empty.obj", b"")
    add("empty.ply", b"")
    add("text.stl", b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0\nendloop\n")
    add("obj_index.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 400\n")
    add("obj_huge_index.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 " + b"9" * 400 + b"\n")
    add("obj_nan.obj", b"v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    for ext, data in good.items():
        for k in range(20):  # truncated anywhere
            cut = int(rng.integers(1, len(data)))
            add(f"cut{k}{ext}", data[:cut])
        for k in range(20):  # bytes replaced anywhere
            b = bytearray(data)
            pos = rng.integers(0, len(b), size=int(rng.integers(1, 50)))
            for p in pos:
                b[p] = int(rng.integers(0, 256))
            add(f"bytes{k}{ext}", bytes(b))
        add(f"random{ext}", rng.integers(0, 256, size=4096, dtype=np.uint8).tobytes())
    return cases


def cli_cases(folder: pathlib.Path) -> list[tuple[str, list[str]]]:
    """Command lines with one absurd value: each must exit 2 with one line on stderr."""
    out = str(folder / "out")
    s = str(EXAMPLE)
    cases: list[tuple[str, list[str]]] = []

    def add(name, argv):
        cases.append((name, argv))

    for val in ("0", "-1", "1e-9", "1e-6", "nan", "inf", "abc", "1e308"):
        add(
            f"edge_length={val}",
            ["rationalize", s, "--auto", "6", "--edge-length", val, "--out", out],
        )
    for val in ("0", "-3", "1000000000", "2.5", "abc", HUGE_INT):
        add(f"auto={val}", ["rationalize", s, "--auto", val, "--out", out])
    for val in ("-1", "1000000000", "abc", HUGE_INT):
        add(
            f"iterations={val}",
            ["rationalize", s, "--auto", "6", "--iterations", val, "--out", out],
        )
    for val in ("0", "-1", "nan", "abc"):
        add(f"tolerance={val}", ["rationalize", s, "--auto", "6", "--tolerance", val, "--out", out])
    for val in ("pp=1e308", "pp=nan", "pp=-1", "pp=abc", "xx=1", "pp", "=1", "pp=inf"):
        add(f"weights={val}", ["rationalize", s, "--auto", "6", "--weights", val, "--out", out])
    for val in ("0", "1", "-4", "1000000000", "abc"):
        add(f"n_planes={val}", ["rationalize", s, "--auto", "6", "--n-planes", val, "--out", out])
    add("missing_surface", ["rationalize", str(folder / "nope.obj"), "--auto", "6", "--out", out])
    add("folder_as_surface", ["rationalize", str(folder), "--auto", "6", "--out", out])
    add("unknown_ext", ["rationalize", str(folder / "x.abc"), "--auto", "6", "--out", out])
    add("out_empty", ["rationalize", s, "--auto", "6", "--out", ""])
    add("out_root", ["rationalize", s, "--auto", "6", "--out", "/"])
    add("out_long", ["rationalize", s, "--auto", "6", "--out", str(folder / ("x" * 300))])
    curve = folder / "curve.json"
    curve.write_text(
        json.dumps({"points": [[-10, 0, 0], [-5, 4, 0], [0, 5, 0], [5, 3.5, 0], [10, 0, 0]]})
    )
    w = ["wunderlich", "--curve", str(curve), "--origin", "0", "-6", "--a0", "-0.3", "--a1", "1"]
    for m, n in (
        ("3000", "3000"),
        ("100000", "100000"),
        ("0", "5"),
        ("-1", "2"),
        ("1", "1"),
        ("abc", "3"),
    ):
        add(f"samples={m}x{n}", [*w, "--samples", m, n, "--out", out])
    for a in ("nan", "inf", "1e308", "abc"):
        add(
            f"a1={a}",
            [
                "wunderlich",
                "--curve",
                str(curve),
                "--origin",
                "0",
                "-6",
                "--a0",
                "-0.3",
                "--a1",
                a,
                "--samples",
                "8",
                "15",
                "--out",
                out,
            ],
        )
    ff = ["formfind", "--kind", "vault", "--size", "10", "8"]
    for nx, ny in (
        ("3000", "3000"),
        ("100000", "2"),
        ("1", "1"),
        ("0", "0"),
        ("-3", "4"),
        ("abc", "4"),
    ):
        add(f"grid={nx}x{ny}", [*ff, "--grid", nx, ny, "--out", out])
    for val in ("nan", "inf", "-1e308", "abc"):
        add(f"load={val}", [*ff, "--grid", "10", "8", "--load", val, "--out", out])
    for val in ("nan", "0", "abc", "1e308"):
        add(f"rise={val}", [*ff, "--grid", "10", "8", "--rise", val, "--out", out])
    for lx in ("nan", "0", "-1", "1e308"):
        add(
            f"size={lx}",
            ["formfind", "--kind", "vault", "--size", lx, "8", "--grid", "10", "8", "--out", out],
        )
    add(
        "fabricate_missing", ["fabricate", str(folder / "nope"), "--beam-height", "1", "--out", out]
    )
    for val in ("0", "-1", "nan", "inf", "abc"):
        add(f"beam_height={val}", ["fabricate", str(folder), "--beam-height", val, "--out", out])
    add("unknown_command", ["frobnicate"])
    add("no_out", ["rationalize", s, "--auto", "6"])
    return cases


def json_cases(folder: pathlib.Path, rng) -> list[tuple[str, list[str]]]:
    """Malformed JSON inputs (PLANES.json, curves, edits, supports): exit 2, one line."""
    out = str(folder / "out")
    s = str(EXAMPLE)
    cases = []
    planes_docs = {
        "deep": DEEP,
        "huge_int": '{"n_planes": ' + HUGE_INT + ', "picks": [{"d": 1, "theta": 90}]}',
        "n_planes_str": '{"n_planes": "abc", "picks": [{"d": 1, "theta": 90}, {"d": 2, "theta": 90}]}',
        "n_planes_list": '{"n_planes": [1], "picks": [{"d": 1, "theta": 90}, {"d": 2, "theta": 90}]}',
        "n_planes_nan": '{"n_planes": NaN, "picks": [{"d": 1, "theta": 90}, {"d": 2, "theta": 90}]}',
        "n_planes_1e9": '{"n_planes": 1000000000, "picks": [{"d": 1, "theta": 90}, {"d": 2, "theta": 90}]}',
        "n_planes_1e6": '{"n_planes": 1000000, "picks": [{"d": 1, "theta": 90}, {"d": 2, "theta": 90}]}',
        "normal_1e308": '[{"normal": [1e308, 1e308, 0], "offset": 1}, {"normal": [1, 0, 0], "offset": 2}]',
        "normal_zero": '[{"normal": [0, 0, 0], "offset": 1}, {"normal": [1, 0, 0], "offset": 2}]',
        "normal_str": '[{"normal": "up", "offset": 1}]',
        "offset_nan": '[{"normal": [1, 0, 0], "offset": NaN}, {"normal": [1, 0, 0], "offset": 2}]',
        "sun_1e308": '{"sun": [[1e308, 0, 1e308]], "points": [[0, 0, 0]]}',
        "empty_list": "[]",
        "null": "null",
        "number": "42",
        "not_json": "{'d': 1}",
        "truncated": '[{"d": 1, "theta": ',
        "picks_1e5": json.dumps(
            {"picks": [{"d": float(k), "theta": 90.0} for k in range(100_000)]}
        ),
        "planes_20000": json.dumps(
            [{"normal": [1, 0, 0], "offset": float(k)} for k in range(20_000)]
        ),
    }
    for name, text in planes_docs.items():
        p = folder / f"planes_{name}.json"
        p.write_text(text)
        cases.append((f"planes:{name}", ["rationalize", s, "--planes", str(p), "--out", out]))
    curve_docs = {
        "deep": DEEP,
        "huge_int": '{"points": [[' + HUGE_INT + ", 0, 0], [1, 0, 0], [2, 1, 0]]}",
        "one_point": '{"points": [[0, 0, 0]]}',
        "strings": '{"points": [["a", "b", "c"], [1, 0, 0], [2, 1, 0]]}',
        "nan": '{"points": [[NaN, 0, 0], [1, 0, 0], [2, 1, 0]]}',
        "not_list": '{"points": 3}',
    }
    for name, text in curve_docs.items():
        p = folder / f"curve_{name}.json"
        p.write_text(text)
        argv = [
            "wunderlich",
            "--curve",
            str(p),
            "--origin",
            "0",
            "-6",
            "--a0",
            "-0.3",
            "--a1",
            "1",
            "--samples",
            "8",
            "15",
            "--out",
            out,
        ]
        cases.append((f"curve:{name}", argv))
    good_curve = folder / "good_curve.json"
    good_curve.write_text(
        json.dumps({"points": [[-10, 0, 0], [-5, 4, 0], [0, 5, 0], [5, 3.5, 0], [10, 0, 0]]})
    )
    edit_docs = {
        "deep": DEEP,
        "vertex_1e20": '{"handles": [{"vertex": 1e20, "target": [0, 0, 1]}]}',
        "vertex_huge": '{"handles": [{"vertex": ' + HUGE_INT + ', "target": [0, 0, 1]}]}',
        "vertex_neg": '{"handles": [{"vertex": -4, "target": [0, 0, 1]}]}',
        "grid_out": '{"handles": [{"grid": [500, 500], "offset": [0, 0, 1]}]}',
        "target_nan": '{"handles": [{"vertex": 3, "target": [NaN, 0, 1]}]}',
        "iterations_huge": '{"iterations": ' + HUGE_INT + "}",
        "iterations_str": '{"iterations": "many"}',
        "weights_bad": '{"weights": {"fair": "x"}}',
        "not_object": "[1, 2]",
    }
    for name, text in edit_docs.items():
        p = folder / f"edit_{name}.json"
        p.write_text(text)
        argv = [
            "wunderlich",
            "--curve",
            str(good_curve),
            "--origin",
            "0",
            "-6",
            "--a0",
            "-0.3",
            "--a1",
            "1",
            "--samples",
            "8",
            "15",
            "--edit",
            str(p),
            "--out",
            out,
        ]
        cases.append((f"edit:{name}", argv))
    surface = folder / "vault_surface.obj"
    v, f = _grid_surface(7)
    v[:, 2] = 2.0 - 0.05 * ((v[:, 0] - 4) ** 2 + (v[:, 1] - 3) ** 2)
    surface.write_bytes(_obj(v, f))
    support_docs = {
        "dashes": "--3\n",
        "huge": HUGE_INT + "\n",
        "neg": "-5\n",
        "out_of_range": "100000\n",
        "float": "1.5\n",
        "json_deep": DEEP,
        "empty": "",
    }
    for name, text in support_docs.items():
        p = folder / f"supports_{name}.txt"
        p.write_text(text)
        argv = [
            "funicular",
            str(surface),
            "--supports",
            str(p),
            "--load",
            "1",
            "--auto",
            "4",
            "--out",
            out,
        ]
        cases.append((f"supports:{name}", argv))
    return cases


def project_cases(folder: pathlib.Path, rng) -> list[tuple[str, pathlib.Path]]:
    """Damaged project files: each must load or raise the loader's ProjectError."""
    from app.project.state import ProjectState

    good = folder / "good.plproj"
    save_project(good, ProjectState())
    data = good.read_bytes()
    cases = []

    def add(name, payload: bytes):
        p = folder / f"{name}.plproj"
        p.write_bytes(payload)
        cases.append((name, p))

    for k in range(10):
        cut = int(rng.integers(1, len(data)))
        add(f"cut{k}", data[:cut])
    for k in range(10):
        b = bytearray(data)
        for p in rng.integers(0, len(b), size=int(rng.integers(1, 30))):
            b[p] = int(rng.integers(0, 256))
        add(f"bytes{k}", bytes(b))
    with zipfile.ZipFile(good) as z:
        doc = json.loads(z.read("project.json"))
        others = {n: z.read(n) for n in z.namelist() if n != "project.json"}
    variants = {
        "deep": DEEP,
        "huge_int": json.dumps(doc).replace(
            '"schema_version": ', '"schema_version": ' + HUGE_INT + ', "x": '
        ),
        "camera_2": json.dumps({**doc, "camera": [[0, 0, 1], [0, 0, 0]]}),
        "not_object": "[]",
    }
    for name, text in variants.items():
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w") as z:
            z.writestr("project.json", text)
            for n, payload in others.items():
                z.writestr(n, payload)
        add(f"json_{name}", buf.getvalue())
    add("random", rng.integers(0, 256, size=2048, dtype=np.uint8).tobytes())
    add("empty", b"")
    return cases


def _cli(argv) -> dict:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse
            code = exc.code if isinstance(exc.code, int) else 2
    text = err.getvalue()
    return {"code": code, "lines": len(text.strip().splitlines()), "stderr": text[-300:]}


def _surface(path) -> dict:
    try:
        load_surface(path)
        return {"outcome": "loaded"}
    except InputError as exc:
        msg = str(exc)
        return {
            "outcome": "refused",
            "names_file": msg.startswith(path.name),
            "lines": msg.count("\n") + 1,
        }
    except Exception as exc:  # noqa: BLE001 - the test reports it
        return {"outcome": f"internal {type(exc).__name__}: {exc}"[:300]}


def _project(path) -> dict:
    try:
        load_project(path)
        return {"outcome": "loaded"}
    except ProjectError:
        return {"outcome": "refused"}
    except Exception as exc:  # noqa: BLE001 - the test reports it
        return {"outcome": f"internal {type(exc).__name__}: {exc}"[:300]}


def run(folder: pathlib.Path, seed: int) -> None:
    rng = np.random.default_rng(seed)
    folder.mkdir(parents=True, exist_ok=True)
    os.environ.setdefault("PLANARLINES_CONFIG_DIR", str(folder / "config"))
    (folder / "surfaces").mkdir(exist_ok=True)
    plan = []
    plan += [("surface", n, p) for n, p in surface_cases(folder / "surfaces", rng)]
    plan += [("cli", n, a) for n, a in cli_cases(folder)]
    plan += [("cli", n, a) for n, a in json_cases(folder, rng)]
    plan += [("project", n, p) for n, p in project_cases(folder, rng)]
    for kind, name, arg in plan:
        print(json.dumps({"start": name}), flush=True)
        t = time.perf_counter()
        res = {"surface": _surface, "cli": _cli, "project": _project}[kind](arg)
        res.update({"kind": kind, "name": name, "seconds": time.perf_counter() - t})
        print(json.dumps(res), flush=True)
    print(
        json.dumps(
            {
                "maxrss_kib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss,
                "children_maxrss_kib": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss,
            }
        )
    )


if __name__ == "__main__":
    import warnings

    warnings.simplefilter("ignore")
    run(pathlib.Path(sys.argv[1]), int(sys.argv[2]))
