"""OBJ and OFF files read in numpy, exactly as the line-by-line parsers read them, or not at all.

:func:`read_obj_fast` and :func:`read_off_fast` read the files CAD programs write (``v`` and
``f`` lines with texture and normal indices, vertex colours, polygons, CRLF; OFF headers and
face colours) with a few passes of numpy over the bytes: 2,000,000 triangles in about 6 s
where the parsers of :mod:`app.io.surfaces` take 13-15 s.  A file they cannot read exactly as
those parsers would (negative OBJ indices, indented or tab-separated tags, a bare tag, an index
written as a float or past the vertices, comments in OFF, line breaks that only
``str.splitlines`` knows, a word that is not a number) gives None, and the caller parses it
line by line, which names the line at fault.  A seeded test compares both on thousands of
generated and damaged files.

Both return the flat polygon form of :func:`app.io.surfaces.parse_obj`: vertices ``(n, 3)``
float64, the faces' vertex indices in a row and their start offsets, int64.
"""

from __future__ import annotations

import re

import numpy as np

__all__ = ["read_obj_fast", "read_off_fast"]

# line breaks of str.splitlines that bytes.splitlines does not know
_SEPARATORS = re.compile(rb"[\x0b\x0c\x1c-\x1e]|\xc2\x85|\xe2\x80[\xa8\xa9]")
_NOT_SEPARATOR_BYTES = bytes(sorted(set(range(256)) - set(b"\x0b\x0c\x1c\x1d\x1e\x85\xa8\xa9")))
# bytes that str.strip may take from the start of a line (ASCII whitespace, controls, and the
# first byte of every non-ASCII character, some of which are Unicode spaces)
_LEADING = np.zeros(256, bool)
_LEADING[[9, 11, 12, 13, 28, 29, 30, 31, 32]] = True
_LEADING[128:] = True
_LINE_END = re.compile(rb"[\r\n]")
_INTEGER_BYTES = b"0123456789 \t\r\n+-"
_WHITESPACE = np.zeros(256, bool)
_WHITESPACE[[9, 10, 11, 12, 13, 32]] = True


def _has_other_line_breaks(data: bytes) -> bool:
    """Whether the bytes hold a line break that str.splitlines knows and bytes.splitlines does
    not (form feed, vertical tab, U+0085, U+2028, ...)."""
    rest = data.translate(None, _NOT_SEPARATOR_BYTES)  # a fast first look
    return bool(rest) and _SEPARATORS.search(data) is not None


def _without_slashed_parts(joined: bytes) -> bytes:
    """OBJ face entries with their texture and normal indices (``/t``, ``/t/n``, ``//n``)
    removed: every byte from a slash to the next whitespace."""
    b = np.frombuffer(joined, np.uint8)
    pos = np.arange(b.size, dtype=np.int32)
    last_space = np.maximum.accumulate(np.where(_WHITESPACE[b], pos, -1))
    last_slash = np.maximum.accumulate(np.where(b == ord("/"), pos, -1))
    return b[last_slash <= last_space].tobytes()


def _numbers(joined: bytes, integers: bool = False) -> np.ndarray | None:
    """The whitespace-separated numbers of ``joined``, or None where one word is not a number
    (with ``integers``, where one is written as a float: ``1.``, ``1e0``, ``inf``)."""
    if integers and joined.translate(None, _INTEGER_BYTES):
        return None
    try:
        return np.fromstring(joined, sep=" ") if joined else np.zeros(0)
    except ValueError:
        return None


def _words_per_line(joined: bytes, n_lines: int) -> np.ndarray:
    """How many whitespace-separated words each of the ``n_lines`` newline-separated lines of
    ``joined`` holds."""
    b = np.frombuffer(joined, np.uint8)
    if b.size == 0:
        return np.zeros(n_lines, np.int64)
    space = _WHITESPACE[b]
    starts = ~space
    starts[1:] &= space[:-1]  # a word begins after whitespace or at the start
    line = np.searchsorted(np.flatnonzero(b == 10), np.flatnonzero(starts))
    return np.bincount(line, minlength=n_lines)[:n_lines].astype(np.int64)


def _first_three(values: np.ndarray, joined: bytes, n: int) -> np.ndarray | None:
    """The first three numbers of each of the ``n`` lines of ``joined`` (whose numbers are
    ``values``), or None where a line holds fewer."""
    words = _words_per_line(joined, n)
    if (words < 3).any() or words.sum() != values.size:
        return None
    if (words == 3).all():
        return values.reshape(n, 3)
    return values[(np.cumsum(words) - words)[:, None] + np.arange(3)]


def _face_indices(values: np.ndarray, base: int, n_vertices: int) -> np.ndarray | None:
    """Face entries as int64 indices (``base`` is 1 for OBJ, 0 for OFF), or None where one is not
    a plain index into the vertices (negative, fractional, zero in OBJ, out of range)."""
    ok = (values >= base) & (values < n_vertices + base) & (values == np.floor(values))
    if not ok.all():
        return None
    return values.astype(np.int64) - base


def _irregular_obj_lines(data: bytes) -> bool:
    """Whether a line of the OBJ bytes is a ``v`` or ``f`` line that :func:`read_obj_fast` would
    not read as :func:`app.io.surfaces.parse_obj` does: indented, with a tab after its tag, or
    a bare tag with nothing after it."""
    if not data:
        return False
    b = np.frombuffer(data, np.uint8)
    starts = np.flatnonzero((b == 10) | (b == 13)) + 1
    starts = np.concatenate([[0], starts[starts < b.size]])
    first = b[starts]
    tag = (first == ord("v")) | (first == ord("f"))
    after = np.where(starts + 1 < b.size, b[np.minimum(starts + 1, b.size - 1)], 10)
    if (tag & ((after == 9) | (after == 10) | (after == 13))).any():
        return True
    indented = starts[_LEADING[first]]
    if indented.size > 1000:  # an indented file: read line by line
        return True
    for i in indented:
        end = _LINE_END.search(data, i)
        text = data[i : end.start() if end else len(data)].decode("utf-8", "replace").strip()
        if text in ("v", "f") or re.match(r"[vf]\s", text):
            return True
    return False


def read_obj_fast(data: bytes) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The vertices, faces and offsets of an OBJ file's bytes, vectorised, for the files CAD
    programs write: ``v x y z`` lines (extra values such as colours ignored), ``f`` lines of
    positive indices (``i``, ``i/t``, ``i/t/n`` or ``i//n``), and anything else ignored as
    :func:`app.io.surfaces.parse_obj` ignores it.  None for a file it does not read exactly as
    that parser would (negative indices, a word that is not a number, an index past the
    vertices, indented tags): that parser then reads it and names the line at fault."""
    if _has_other_line_breaks(data) or _irregular_obj_lines(data):
        return None
    lines = data.splitlines()
    vertex_lines = [line[2:] for line in lines if line[:2] == b"v "]
    face_lines = [line[2:] for line in lines if line[:2] == b"f "]
    del lines
    n = len(vertex_lines)
    if n == 0 or not face_lines:  # nothing to read fast: the careful parser says what is missing
        return None
    joined = b"\n".join(vertex_lines)
    values = _numbers(joined)
    if values is None:
        return None
    vertices = _first_three(values, joined, n)  # extra values (w, colours) ignored
    if vertices is None:
        return None
    del joined, vertex_lines
    joined = b"\n".join(face_lines)
    del face_lines
    if b"/" in joined:  # texture and normal indices carry no geometry
        if joined.startswith(b"/") or any(s + b"/" in joined for s in (b" ", b"\t", b"\n")):
            return None  # an entry with no vertex index
        joined = _without_slashed_parts(joined)
    values = _numbers(joined, integers=True)
    if values is None:
        return None
    sizes = _words_per_line(joined, joined.count(b"\n") + 1 if joined else 0)
    if sizes.sum() != values.size:
        return None
    conn = _face_indices(values, 1, n)
    if conn is None:
        return None
    offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    return np.ascontiguousarray(vertices, np.float64), conn, offsets


def read_off_fast(data: bytes) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The vertices, faces and offsets of an OFF file's bytes, vectorised, as
    :func:`app.io.surfaces.parse_off` reads them (vertex colours and face colours ignored);
    None for a file with comments, a damaged header or body, or an index past the vertices,
    which that parser then reads and names what is wrong."""
    if b"#" in data or _has_other_line_breaks(data):
        return None
    lines = [line for line in data.splitlines() if line.strip()]
    if not lines:
        return None
    header = lines[0].split()
    if header[0] not in (b"OFF", b"COFF", b"NOFF", b"CNOFF"):
        return None
    rest, body = header[1:], 1
    if not rest:
        if len(lines) < 2:
            return None
        rest, body = lines[1].split(), 2
    try:
        nv, nf = int(rest[0]), int(rest[1])
    except (ValueError, IndexError):
        return None
    if nv < 0 or nf < 0 or len(lines) < body + nv + nf:
        return None
    joined = b"\n".join(lines[body : body + nv])
    values = _numbers(joined)
    if values is None:
        return None
    vertices = _first_three(values, joined, nv)  # vertex colours ignored
    if vertices is None:
        return None
    joined = b"\n".join(lines[body + nv : body + nv + nf])
    del lines
    values = _numbers(joined, integers=True)
    if values is None:
        return None
    words = _words_per_line(joined, nf)
    if words.sum() != values.size or (words < 1).any():
        return None
    starts = np.cumsum(words) - words
    counts = values[starts]
    if not ((counts >= 0) & (counts == np.floor(counts)) & (counts <= words - 1)).all():
        return None
    sizes = counts.astype(np.int64)
    offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    # entry k of face i sits after that face's count word
    within = np.arange(offsets[-1], dtype=np.int64) - np.repeat(offsets[:-1], sizes)
    conn = _face_indices(values[np.repeat(starts + 1, sizes) + within], 0, nv)
    if conn is None:
        return None
    return np.ascontiguousarray(vertices, np.float64), conn, offsets
