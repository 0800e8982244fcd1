"""The headless output conventions shared by every command.

Results go to ``--out DIR`` as ``mesh.obj`` (the quad mesh), ``polylines.json`` and
``report.json``, written through :func:`result_folder`: into a temporary folder beside
``DIR`` that replaces ``DIR`` in one rename when the command succeeds, marked by the file
``.planarlines-result``.  ``polylines.json`` is::

    {"families": [{"name": "U", "polylines": [{"vertices": [i, ...],
                   "plane": {"normal": [x, y, z], "offset": d}}]}]}

with 0-based indices into mesh.obj; ``plane`` is present for every polyline constrained to be
planar (points x of the plane satisfy normal · x = offset).
"""

from __future__ import annotations

import contextlib
import datetime
import errno
import fcntl
import json
import os
import pathlib
import re
import shutil
import stat
import tempfile
from collections.abc import Iterable, Iterator

import numpy as np

from app.io.atomic import atomic_write, current_umask
from solver import __version__
from solver.core.errors import InputError
from solver.core.mesh import PolylineFamily, QuadMesh

__all__ = [
    "MARKER",
    "MARKER_FORMAT",
    "OUTPUT_NAMES",
    "FailedRun",
    "read_quad_mesh",
    "result_folder",
    "polylines_document",
    "write_json",
    "write_quad_obj",
]


MARKER = ".planarlines-result"
MARKER_FORMAT = "planarlines-result"

# every file a command writes into its result folder; a folder of these alone, without a
# marker, is the result of an earlier version of planarlines
OUTPUT_NAMES = frozenset(
    {
        "mesh.obj",
        "polylines.json",
        "report.json",
        "heatmap.png",
        "heatmap.npz",
        "screenshot.png",
        "forces.json",
        "airy.obj",
        "design_airy.obj",
        "reciprocal.obj",
        "surface.obj",
        "splines.json",
        "beams.obj",
        "beams.dxf",
        "panels.json",
        "panels.csv",
        "nodes.json",
        "nodes.csv",
        "model.3dm",
        "shading.png",
        "shading.json",
    }
)

_MAX_MARKER_BYTES = 1 << 20
_RANDOM = "[a-z0-9_]{8}"  # the random part of the names tempfile makes
# a temporary file of app.io.atomic that a killed run left: .NAME.XXXXXXXX.tmpSUFFIX
_STALE_FILE = re.compile(rf"\.(?P<name>.+)\.{_RANDOM}\.tmp(\.[^.]*)?")
# errors of the storage itself, which name no file when a write or a sync fails
_STORAGE_ERRORS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EFBIG, errno.EIO})


class FailedRun(InputError):
    """A run that ends in a diagnosis, not a result (a propagation that breaks down, a mesh
    that would fold): raised inside :func:`result_folder` once the report saying why is
    written, it puts that folder (the report, no mesh) in place of the previous result, marked
    ``"status": "failed"``, and is then reported as bad input (exit 2)."""


@contextlib.contextmanager
def result_folder(
    path, *, command: str, force: bool = False, inputs: Iterable = ()
) -> Iterator[pathlib.Path]:
    """The result folder ``--out path`` of ``command``: yields a new, empty temporary folder
    beside ``path`` for the command to write into.

    When the block ends without an exception, the marker file ``.planarlines-result``
    (``{"format", "command", "version", "status", "time", "files"}``) is added and the
    temporary folder takes the place of ``path`` by renames on one file system: the previous
    folder is renamed aside, the new one renamed in, the previous one removed.  When the block
    raises :class:`FailedRun`, the same happens with ``"status": "failed"``.  On any other
    exception the temporary folder is removed and ``path`` stays as it was.

    ``path`` may be new, empty, or an earlier result (its marker lists every file in it, or,
    from an earlier version, it holds only files named like the commands' outputs).  Any other
    folder is refused unless ``force``; then the new files are moved into it one by one (each
    atomically, the files the folder's marker lists as an earlier result's and this run does
    not write removed, nothing else touched).  Never used as ``path``: an empty name, the root,
    the current or the home folder or a folder holding them, a folder holding one of
    ``inputs`` (results never replace the files they are made from), a symbolic link (it is
    not followed).  Files a killed run left (temporary files of :mod:`app.io.atomic` inside
    ``path``, temporary folders beside it that no running command holds) are removed first.

    Raises
    ------
    InputError
        For a ``path`` refused as above, and for every error of the file system while the
        folder is prepared, written or moved (read-only, full, a name too long, no
        permission), with ``path`` and the reason.
    """
    shown = os.fspath(path)
    folder = _target(shown)
    try:
        _sweep(folder.parent, folder.name)  # first: it may put a previous result back
        state, mode, earlier = _inspect(shown, folder, force, inputs)
        if state != "new":
            _remove_stale_files(folder)
        folder.parent.mkdir(parents=True, exist_ok=True)
        work, lock = _new_work_folder(folder)
    except OSError as exc:
        raise InputError(f"--out {shown}: cannot write the results: {_reason(exc)}") from None
    committed = False
    try:
        try:
            yield work
        except FailedRun:
            _commit(work, folder, shown, state, mode, earlier, command, "failed")
            committed = True
            raise
        _commit(work, folder, shown, state, mode, earlier, command, "ok")
        committed = True
    except OSError as exc:
        if not _about_output(exc, work, folder):
            raise
        raise InputError(f"--out {shown}: cannot write the results: {_reason(exc)}") from None
    finally:
        if not committed:
            shutil.rmtree(work, ignore_errors=True)
        os.close(lock)


def _reason(exc: OSError) -> str:
    return exc.strerror or str(exc)


def _target(shown: str) -> pathlib.Path:
    """The folder ``--out shown`` names (its parent resolved, the folder itself not followed),
    after the refusals of :func:`result_folder` that need no look inside."""
    if not shown:
        raise InputError("--out: the name is empty; give a folder for the results")
    absolute = pathlib.Path(os.path.abspath(shown))
    if not absolute.name:
        raise InputError(f"--out {shown}: is the root folder; give a folder of its own")
    try:
        folder = absolute.parent.resolve() / absolute.name
    except OSError as exc:
        raise InputError(f"--out {shown}: cannot write the results: {_reason(exc)}") from None
    for what, place in (("the current folder", _cwd()), ("the home folder", _home())):
        if place is not None and place.is_relative_to(folder):
            raise InputError(f"--out {shown}: is or holds {what}; give a folder of its own")
    return folder


def _cwd() -> pathlib.Path | None:
    try:
        return pathlib.Path.cwd().resolve()
    except OSError:
        return None


def _home() -> pathlib.Path | None:
    try:
        return pathlib.Path.home().resolve()
    except (OSError, RuntimeError):
        return None


def _inspect(
    shown: str, folder: pathlib.Path, force: bool, inputs: Iterable
) -> tuple[str, int, frozenset[str]]:
    """What ``folder`` is: ``"new"`` (it does not exist), ``"result"`` (empty, or an earlier
    result) or ``"foreign"`` (anything else; only with ``force``); the mode the new folder
    gets; the files of an earlier result in it."""
    try:
        st = folder.lstat()
    except FileNotFoundError:
        return "new", 0o777 & ~current_umask(), frozenset()
    if stat.S_ISLNK(st.st_mode):
        raise InputError(
            f"--out {shown}: is a symbolic link (to {os.readlink(folder)}); give the folder "
            "itself or a new name"
        )
    if not stat.S_ISDIR(st.st_mode):
        raise InputError(f"--out {shown}: exists and is not a folder")
    for given in inputs:
        if given is None:
            continue
        source = pathlib.Path(os.path.abspath(os.fspath(given))).resolve()
        if source.is_relative_to(folder):
            raise InputError(
                f"--out {shown}: holds the input {os.fspath(given)}; results do not replace "
                "what they are made from, so choose another folder"
            )
    with os.scandir(folder) as it:
        entries = {e.name: e.is_file(follow_symlinks=False) for e in it}
    names = {n for n, is_file in entries.items() if not (is_file and _is_stale_file(n))}
    plain = all(entries[n] for n in names)
    if MARKER in names:
        listed = _marker_files(folder / MARKER)
        files = names - {MARKER}
        if listed is not None and plain and files <= listed:
            return "result", stat.S_IMODE(st.st_mode), frozenset(files)
        earlier = frozenset(files & listed) if listed is not None else frozenset()
    elif plain and names <= OUTPUT_NAMES:
        return "result", stat.S_IMODE(st.st_mode), frozenset(names)
    else:
        earlier = frozenset()
    if not force:
        raise InputError(
            f"--out {shown}: not empty and not a planarlines result folder; choose an empty "
            "or new folder, or add --force"
        )
    return "foreign", stat.S_IMODE(st.st_mode), earlier


def _marker_files(path: pathlib.Path) -> frozenset[str] | None:
    """The files a result's marker lists, or None where ``path`` is no marker of ours."""
    try:
        st = path.lstat()
        if not stat.S_ISREG(st.st_mode) or st.st_size > _MAX_MARKER_BYTES:
            return None
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return None
    if not isinstance(doc, dict) or doc.get("format") != MARKER_FORMAT:
        return None
    files = doc.get("files")
    if not isinstance(files, list) or not all(isinstance(f, str) for f in files):
        return None
    return frozenset(files)


def _is_stale_file(name: str) -> bool:
    m = _STALE_FILE.fullmatch(name)
    return m is not None and (m["name"] in OUTPUT_NAMES or m["name"] == MARKER)


def _remove_stale_files(folder: pathlib.Path) -> None:
    with os.scandir(folder) as it:
        stale = [e.path for e in it if e.is_file(follow_symlinks=False) and _is_stale_file(e.name)]
    for name in stale:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(name)


def _sweep(parent: pathlib.Path, name: str) -> None:
    """Remove the temporary folders of killed runs beside ``parent / name`` (those of running
    commands are locked and stay); if a run was killed between the two renames of its
    commit, the previous result it had renamed aside is put back first."""
    pattern = re.compile(rf"\.{re.escape(name)}\.planarlines-(?P<kind>tmp|old)-{_RANDOM}")
    try:
        with os.scandir(parent) as it:
            found = sorted(
                (e.name, m["kind"])
                for e in it
                if (m := pattern.fullmatch(e.name)) and e.is_dir(follow_symlinks=False)
            )
    except OSError:
        return
    for entry, kind in found:  # "old" before "tmp"
        path = parent / entry
        with _locked(path) as mine:
            if not mine:
                continue
            if kind == "old" and not os.path.lexists(parent / name):
                with contextlib.suppress(OSError):  # a previous result is never swept away
                    os.rename(path, parent / name)
                continue
            shutil.rmtree(path, ignore_errors=True)


def _new_work_folder(folder: pathlib.Path) -> tuple[pathlib.Path, int]:
    """A new temporary folder beside ``folder``, locked for as long as the descriptor returned
    with it stays open (while the command runs), so that no other run sweeps it away."""
    for _ in range(3):
        work = tempfile.mkdtemp(prefix=f".{folder.name}.planarlines-tmp-", dir=folder.parent)
        fd = os.open(work, os.O_RDONLY | os.O_DIRECTORY)
        fcntl.flock(fd, fcntl.LOCK_EX)
        if os.fstat(fd).st_nlink > 0:
            return pathlib.Path(work), fd
        os.close(fd)  # another run swept it before the lock was taken: take a new one
    raise OSError(errno.EAGAIN, "another run keeps removing the temporary folder", work)


@contextlib.contextmanager
def _locked(path: pathlib.Path) -> Iterator[bool]:
    """Try to lock the folder ``path`` for the block, without waiting (a lock ends with its
    process, however that ends); yields whether the lock was got."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY)
    except OSError:
        yield False
        return
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            got = True
        except OSError:
            got = False
        yield got
    finally:
        os.close(fd)


def _commit(
    work: pathlib.Path,
    folder: pathlib.Path,
    shown: str,
    state: str,
    mode: int,
    earlier: frozenset[str],
    command: str,
    status: str,
) -> None:
    """Mark the finished folder ``work`` and put it in place of ``folder``."""
    files = sorted(os.listdir(work))
    marker = {
        "format": MARKER_FORMAT,
        "command": command,
        "version": __version__,
        "status": status,
        "time": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "files": files,
    }
    atomic_write(work / MARKER, json.dumps(marker, indent=2) + "\n")
    if state == "foreign":
        _merge(work, folder, shown, files, earlier)
    elif state == "new":
        os.chmod(work, mode)
        os.rename(work, folder)  # a folder made meanwhile: replaced if empty, else an error
    else:
        os.chmod(work, mode)
        aside = pathlib.Path(
            tempfile.mkdtemp(prefix=f".{folder.name}.planarlines-old-", dir=folder.parent)
        )
        with _locked(folder):  # the lock goes aside with the folder
            try:
                os.rename(folder, aside)  # replaces the empty folder that holds the name
            except BaseException:
                with contextlib.suppress(OSError):
                    aside.rmdir()
                raise
            try:
                os.rename(work, folder)
            except BaseException:
                os.rename(aside, folder)
                raise
        shutil.rmtree(aside, ignore_errors=True)
    with contextlib.suppress(OSError):  # make the renames durable
        fd = os.open(folder.parent, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _merge(
    work: pathlib.Path, folder: pathlib.Path, shown: str, files: list[str], earlier: frozenset
) -> None:
    """``--force`` into a folder that is not only a result: move the new files in one by one
    (a link in the way is replaced, not followed), remove the earlier result's files this run
    did not write, the marker last."""
    for name in files:
        dest = folder / name
        if dest.is_dir() and not dest.is_symlink():
            raise InputError(f"--out {shown}: holds a folder {name} where a result file goes")
    for name in files:
        os.replace(work / name, folder / name)
    for name in earlier - set(files):
        dest = folder / name
        with contextlib.suppress(FileNotFoundError):
            if not stat.S_ISDIR(dest.lstat().st_mode):
                dest.unlink()
    os.replace(work / MARKER, folder / MARKER)
    os.rmdir(work)


def _about_output(exc: OSError, work: pathlib.Path, folder: pathlib.Path) -> bool:
    """Whether ``exc`` is an error of writing the results (not, say, of reading an input)."""
    names = [n for n in (exc.filename, exc.filename2) if isinstance(n, str | bytes)]
    if not names:
        return exc.errno in _STORAGE_ERRORS
    for name in names:
        p = pathlib.Path(os.path.abspath(os.fsdecode(name)))
        if p.is_relative_to(work) or p.is_relative_to(folder):
            return True
        if p.parent == folder.parent and p.name.startswith(f".{folder.name}.planarlines-"):
            return True
    return False


# the largest input file read: a FORCES.json of 100,000 edges has 3 MB, the polylines.json of
# the largest mesh the commands make (250,000 vertices) 4 MB; Python holds 100 MB of JSON
# numbers in about 1 GB
MAX_INPUT_BYTES = 100 * 2**20


def read_json(path, what: str = "", *, finite: bool = True) -> object:
    """Parse a JSON input file; every failure is an InputError naming the file and the place.

    Refused besides malformed JSON: a file over :data:`MAX_INPUT_BYTES`, nesting deeper than
    Python's recursion limit, integers of more than 30 digits (an index or a count never has
    them; Python would refuse 4,300) and, unless ``finite`` is False (a report that recorded
    a non-finite measure), numbers beyond the floats (1e400) and the constants NaN, Infinity
    and -Infinity (not JSON, but Python's parser accepts them).
    """
    p = pathlib.Path(path)
    label = f"{what} {p.name}" if what else p.name

    def parse_int(digits: str) -> int:
        if len(digits.lstrip("-")) > 30:
            raise InputError(
                f"{label}: a whole number of {len(digits.lstrip('-')):,} digits "
                f"({digits[:12]}...); at most 30 digits"
            )
        return int(digits)

    def parse_float(text: str) -> float:
        value = float(text)
        if not np.isfinite(value):
            shown = text if len(text) <= 24 else f"{text[:20]}..."
            raise InputError(f"{label}: the number {shown} is beyond the floating-point range")
        return value

    def parse_constant(name: str):
        raise InputError(f"{label}: {name} is not a number that JSON allows")

    numbers = {"parse_float": parse_float, "parse_constant": parse_constant} if finite else {}
    try:
        size = p.stat().st_size
        if size > MAX_INPUT_BYTES:
            raise InputError(
                f"{label}: the file has {size / 2**20:,.0f} MB (at most {MAX_INPUT_BYTES // 2**20} MB)"
            )
        return json.loads(p.read_text(encoding="utf-8"), parse_int=parse_int, **numbers)
    except FileNotFoundError:
        raise InputError(f"{label}: no such file ({p})") from None
    except IsADirectoryError:
        raise InputError(f"{label}: is a folder, not a file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{label}: cannot read the file: {exc}") from None
    except json.JSONDecodeError as exc:
        raise InputError(
            f"{label}: not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})"
        ) from None
    except RecursionError:
        raise InputError(f"{label}: lists or objects nested too deeply") from None


def write_json(path, document, *, compact: bool = False) -> None:
    """Write JSON atomically; ``compact`` for large index lists (polylines.json)."""
    if compact:
        text = json.dumps(document, separators=(",", ":"), default=_json_default)
    else:
        text = json.dumps(document, indent=2, default=_json_default)
    atomic_write(path, text + "\n")


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    if isinstance(o, np.bool_):
        return bool(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def write_quad_obj(
    path, vertices: np.ndarray, faces: np.ndarray, *, header: str = "", polygons=()
) -> None:
    """OBJ with 1-based quad faces, then the ``polygons`` (the planar triangles, pentagons...
    of a mesh cut to the design's boundary); coordinates with 17 significant digits (exact
    float64)."""
    lines = [f"# {line}" for line in header.splitlines()] if header else []
    lines += [f"v {x:.17g} {y:.17g} {z:.17g}" for x, y, z in np.asarray(vertices, np.float64)]
    lines += ["f " + " ".join(str(int(i) + 1) for i in f) for f in np.asarray(faces, np.int64)]
    lines += ["f " + " ".join(str(int(i) + 1) for i in f) for f in polygons]
    atomic_write(path, "\n".join(lines) + "\n")


def read_quad_mesh(path, *, polygons: bool = False) -> QuadMesh:
    """Read a quad mesh from OBJ or OFF.

    Every face must be a quad, unless ``polygons``: then the faces of other sizes (the planar
    triangles, pentagons... of a mesh cut to its design's boundary, as ``rationalize`` writes
    them after the quads) are the mesh's polygons; such a mesh has no polyline families (its
    polylines are in ``polylines.json`` beside it).
    """
    from app.io.surfaces import GarbledFile, parse_obj, parse_off

    p = pathlib.Path(path)
    label = p.name
    if p.suffix.lower() not in (".obj", ".off"):
        raise InputError(f"{label}: a quad mesh must be an .obj or .off file")
    if not p.is_file():
        raise InputError(f"{label}: no such file ({p})")
    try:
        v, conn, offsets = (parse_obj if p.suffix.lower() == ".obj" else parse_off)(
            p.read_text(encoding="utf-8")
        )
    except GarbledFile as exc:
        raise InputError(f"{label}: cannot read the file: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{label}: cannot read the file: {exc}") from None
    sizes = np.diff(offsets)
    if sizes.size == 0:
        raise InputError(f"{label}: the file has no faces")
    quad = sizes == 4
    if not polygons and not quad.all():
        k = int(np.flatnonzero(~quad)[0])
        raise InputError(
            f"{label}: face {k} has {int(sizes[k])} vertices; a quad mesh needs 4 per face "
            "(a mesh cut to its design's boundary holds polygons too: optimise it by running "
            "rationalize again, or give rationalize --no-trim for a mesh of quads only)"
        )
    if polygons and np.any(sizes < 3):
        k = int(np.flatnonzero(sizes < 3)[0])
        raise InputError(f"{label}: face {k} has {int(sizes[k])} vertices; a face needs 3 or more")
    starts = offsets[:-1]
    quads = conn[starts[quad][:, None] + np.arange(4)] if quad.any() else np.zeros((0, 4), int)
    others = [conn[a:b] for a, b, q in zip(offsets[:-1], offsets[1:], quad, strict=True) if not q]
    try:
        if not others:
            return QuadMesh(v, quads)
        none = (PolylineFamily("U", ()), PolylineFamily("V", ()))
        return QuadMesh(v, quads, polygons=others, families=none)
    except InputError as exc:
        raise InputError(f"{label}: {exc}") from None


def polylines_document(
    mesh: QuadMesh, *, planes=(), plane_normals=None, plane_offsets=None, families=("U", "V")
) -> dict:
    """The polylines.json document; every polyline that a plane constraint covers gets its plane.

    A polyline split into planar pieces is listed piece by piece, each with its plane (and so
    is a polyline of which only a piece is planar).
    """
    by_family: dict[str, dict[int, list]] = {}
    for k, pc in enumerate(planes):
        by_family.setdefault(pc.family, {}).setdefault(pc.index, []).append(k)
    out = []
    for fam in mesh.families:
        if fam.name not in families:
            continue
        entries = []
        constrained = by_family.get(fam.name, {})
        for pl in fam.polylines:
            ks = constrained.get(pl.index, [])
            whole = [k for k in ks if np.isin(pl.vertices, planes[k].vertices).all()]
            pieces = [k for k in ks if not whole and np.isin(planes[k].vertices, pl.vertices).all()]
            if len(pieces) == 1 and len(planes[pieces[0]].vertices) < len(pl.vertices):
                # one planar piece of a longer polyline (a PP+F beam between its supports,
                # the polyline running on along the wall): the piece, with its plane
                k = pieces[0]
                entries.append(
                    {
                        "vertices": planes[k].vertices.tolist(),
                        "piece": 0,
                        "plane": _plane(plane_normals[k], plane_offsets[k]),
                    }
                )
            elif len(pieces) <= 1:
                e = {"vertices": pl.vertices.tolist()}
                if pl.closed:
                    e["closed"] = True
                k = (whole or pieces or [None])[0]
                if k is not None:
                    e["plane"] = _plane(plane_normals[k], plane_offsets[k])
                entries.append(e)
            else:  # a piecewise-planar polyline: one entry per planar piece
                for n, k in enumerate(pieces):
                    entries.append(
                        {
                            "vertices": planes[k].vertices.tolist(),
                            "piece": n,
                            "plane": _plane(plane_normals[k], plane_offsets[k]),
                        }
                    )
        out.append({"name": fam.name, "polylines": entries})
    return {"families": out}


def fitted_polylines_document(mesh: QuadMesh, *, families=("U", "V")) -> dict:
    """polylines.json for a mesh without plane constraints (the result of a design mode): each
    polyline with its best-fit plane and its δ_P (max distance to that plane over the
    polyline's bounding-box diameter), so fabrication sees how planar each beam is."""
    from solver.core.metrics import best_fit_plane, polyline_planarity

    out = []
    for fam in mesh.families:
        if fam.name not in families:
            continue
        lines = [pl.vertices for pl in fam.polylines]
        delta = polyline_planarity(mesh.vertices, lines)
        entries = []
        for pl, d in zip(fam.polylines, delta, strict=True):
            normal, offset, _ = best_fit_plane(mesh.vertices[pl.vertices])
            e = {"vertices": pl.vertices.tolist(), "plane": _plane(normal, offset)}
            e["delta_P"] = float(d)
            if pl.closed:
                e["closed"] = True
            entries.append(e)
        out.append({"name": fam.name, "polylines": entries})
    return {"families": out}


FORCE_CONVENTION = (
    "sum_j w_ij (v_i - v_j) = (0, 0, p_i) at free vertices; p > 0 downward; w > 0 compression"
)


def forces_document(edges, w, supports, loads) -> dict:
    """forces.json: ``{"edges": [[i, j, w], ...], "supports": [...], "loads": [[i, p], ...]}``."""
    supp = np.asarray(supports, np.int64)
    free = np.setdiff1d(np.arange(len(loads)), supp)
    return {
        "convention": FORCE_CONVENTION,
        "edges": [
            [int(a), int(b), float(x)]
            for (a, b), x in zip(np.asarray(edges), np.asarray(w), strict=True)
        ],
        "supports": [int(i) for i in supp],
        "loads": [[int(i), float(loads[i])] for i in free],
    }


def _plane(normal, offset) -> dict:
    return {"normal": [float(c) for c in normal], "offset": float(offset)}
