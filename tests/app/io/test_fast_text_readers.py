"""The vectorised OBJ and OFF readers read every file exactly as the careful line-by-line
parsers do, or hand it to them: a seeded corpus of files as CAD programs write them (texture
and normal indices, vertex colours, polygons, CRLF) and of the same files damaged byte by
byte."""

from __future__ import annotations

import numpy as np
import pytest

from app.io.mesh_readers import GarbledFile
from app.io.surfaces import load_surface, parse_obj, parse_off
from app.io.text_meshes import read_obj_fast, read_off_fast

# bytes a damaged file gains: separators, signs, digits, tags, Unicode spaces' first bytes
NOISE = list(b" \t\n\r\x0c\xa0\xc2/-0123456789vf.#xe")


def obj_bytes(rng) -> bytes:
    out = ["# exported", "o roof"]
    nv = 0
    for _ in range(int(rng.integers(3, 30))):
        extra = " ".join(f"{x:.3f}" for x in rng.random(rng.choice([0, 0, 1, 3])))
        out.append(f"v {rng.normal():.6g} {rng.normal():.6g} {rng.normal():.6g} {extra}".rstrip())
        nv += 1
        if rng.random() < 0.3:
            out.append(f"vt {rng.random():.4f} {rng.random():.4f}")
    style = ("{}", "{}/1", "{}/1/2", "{}//3")
    for _ in range(int(rng.integers(1, 20))):
        idx = rng.integers(1, nv + 1, rng.choice([3, 3, 4, 5]))
        form = style[int(rng.integers(4))]
        out.append("f " + " ".join(form.format(i) for i in idx))
    return (("\r\n" if rng.random() < 0.3 else "\n").join(out) + "\n").encode()


def off_bytes(rng) -> bytes:
    nv, nf = int(rng.integers(3, 20)), int(rng.integers(1, 10))
    head = ("OFF\n{} {} 0\n", "OFF {} {} 0\n", "COFF\n{} {} 0\n")[int(rng.integers(3))]
    lines = [
        " ".join(f"{x:.5g}" for x in rng.normal(size=3 + rng.choice([0, 0, 4]))) for _ in range(nv)
    ]
    for _ in range(nf):
        k = int(rng.choice([3, 4, 5]))
        colour = [1, 2, 3] if rng.random() < 0.2 else []
        lines.append(" ".join(map(str, [k, *rng.integers(0, nv, k), *colour])))
    return (head.format(nv, nf) + "\n".join(lines) + "\n").encode()


def damaged(data: bytes, rng) -> bytes:
    b = bytearray(data)
    for _ in range(int(rng.integers(1, 4))):
        i, op = int(rng.integers(len(b))), int(rng.integers(3))
        if op == 0:
            b[i] = int(rng.choice(NOISE))
        elif op == 1:
            del b[i]
        else:
            b.insert(i, int(rng.choice(NOISE)))
    return bytes(b)


@pytest.mark.parametrize(
    ("make", "fast", "careful"),
    [(obj_bytes, read_obj_fast, parse_obj), (off_bytes, read_off_fast, parse_off)],
    ids=["obj", "off"],
)
def test_the_fast_reader_agrees_with_the_careful_parser(make, fast, careful):
    rng = np.random.default_rng(20261223)
    read_fast = handed_on = 0
    for trial in range(3000):
        data = make(rng)
        if trial % 2:
            data = damaged(data, rng)
        got = fast(data)
        if got is None:
            handed_on += 1
            continue
        read_fast += 1
        expected = careful(data.decode("utf-8", "replace"))  # must not raise: fast read it
        for a, b in zip(got, expected, strict=True):
            assert a.dtype == b.dtype and np.array_equal(a, b), data
    # every intact file (half the corpus) is read fast; damaged ones fall to the careful parser
    assert read_fast >= 1500 and handed_on >= 300, (read_fast, handed_on)


def test_obj_forms_the_fast_reader_reads():
    data = (
        b"# a quad and a triangle, texture and normal indices, a coloured vertex\r\n"
        b"v 0 0 0 1 0 0\r\nv 1 0 0\r\nv 1 1 0\r\nv 0 1 0.5\r\nvt 0 0\r\nvn 0 0 1\r\n"
        b"f 1/1/1 2/1/1 3/1/1 4/1/1\r\nf 1//1 3//1 4//1\r\n"
    )
    vertices, conn, offsets = read_obj_fast(data)
    assert vertices.tolist() == [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0.5]]
    assert conn.tolist() == [0, 1, 2, 3, 0, 2, 3] and offsets.tolist() == [0, 4, 7]


@pytest.mark.parametrize(
    ("data", "faces"),
    [
        (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\n", [0, 1, 2]),  # relative indices
        (b"v 0 0 0\nv 1 0 0\nv 0 1 0\n  f 1 2 3\n", [0, 1, 2]),  # an indented face
        (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf\t1 2 3\n", []),  # a tab after the tag: no face
        (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1. 2 3\n", None),  # an index written as a float
        (b"v 0 0 0\nv 1 0 0\nv 0 1\nf 1 2 3\n", None),  # a vertex of two numbers
        (b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", [0, 1, 3]),  # past the vertices: validated later
        (b"\xff\xfe\x00garbage", None),
    ],
)
def test_obj_files_handed_to_the_careful_parser(data, faces):
    assert read_obj_fast(data) is None
    if faces is None:
        with pytest.raises((GarbledFile, UnicodeDecodeError)):
            parse_obj(data.decode("utf-8"))
    else:
        assert parse_obj(data.decode("utf-8"))[1].tolist() == faces


def test_off_with_comments_goes_to_the_careful_parser():
    data = b"OFF\n# a comment\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"
    assert read_off_fast(data) is None
    assert parse_off(data.decode())[1].tolist() == [0, 1, 2]


@pytest.mark.parametrize("ext", [".obj", ".off"])
def test_a_large_file_loads_the_same_either_way(tmp_path, ext):
    """A 20,000-triangle grid: load_surface (the fast reader) gives the careful parser's
    surface."""
    n = 101
    x, y = np.meshgrid(np.linspace(0, 10, n), np.linspace(0, 8, n), indexing="ij")
    v = np.stack([x, y, np.sin(x) * np.cos(y)], -1).reshape(-1, 3)
    a = (np.arange(n - 1)[:, None] * n + np.arange(n - 1)).ravel()
    f = np.r_[np.c_[a, a + n, a + 1], np.c_[a + 1, a + n, a + n + 1]]
    path = tmp_path / f"grid{ext}"
    xyz = [" ".join(repr(float(c)) for c in p) for p in v]
    if ext == ".obj":
        text = "".join(f"v {p}\n" for p in xyz)
        text += "".join(f"f {i + 1}/{i + 1} {j + 1}/{j + 1} {k + 1}/{k + 1}\n" for i, j, k in f)
    else:
        text = f"OFF\n{len(v)} {len(f)} 0\n" + "".join(f"{p}\n" for p in xyz)
        text += "".join(f"3 {i} {j} {k}\n" for i, j, k in f)
    path.write_text(text)
    fast = (read_obj_fast if ext == ".obj" else read_off_fast)(text.encode())
    assert fast is not None
    surface = load_surface(path)
    assert np.array_equal(surface.vertices, v) and np.array_equal(surface.faces, f)
