"""Reading a project zip that may be hostile: within limits, refusing what is not a project.

A project file (or an autosave) may come from anywhere, so :mod:`app.project.files` reads it
through the functions here, which never let a file make the program use more than about
2 GiB, hang, or fail with anything but a message:

* only a regular file is opened (a symlink to one is followed): a named pipe, a device (a
  symlink to ``/dev/zero``), a socket or a folder is refused from :func:`os.stat` before it
  is opened, and checked again on the open descriptor;
* sizes are read from the zip directory before anything is inflated: a member larger than
  its limit, a deflated member that claims more than deflate can produce from its bytes
  (:data:`MAX_DEFLATE_RATIO`), an encrypted member or another compression method is refused,
  and so is a zip whose directory is larger than :data:`MAX_DIRECTORY_BYTES` (zipfile keeps
  every entry of it in memory);
* ``project.json`` is parsed with limits on its depth, on the number of its values and on
  the size of its integers (a 400-digit integer does not reach a ``float()`` somewhere);
* of ``arrays.npz`` only the arrays the document names are read; the others are never
  inflated.  Each array's ``.npy`` header must announce exactly the bytes its member holds,
  so an array is never allocated larger than what the directory declared.

The limits, chosen so that a project at every limit at once stays within the budget: the
loader holds an array twice for a moment (as read, then as the state's copy) and a JSON
document two or three times (as parsed, as the state's copies of the history and the panel
states), while the interpreter, numpy and the window take a few hundred MB of their own.

======================================  ====================================================
``project.json``                        :data:`MAX_JSON_BYTES` (16 MiB) of text,
                                        :data:`MAX_JSON_VALUES` values (2 000 000),
                                        :data:`MAX_JSON_DEPTH` levels (64), integers within
                                        int64
each array of ``arrays.npz``            :data:`MAX_ARRAY_BYTES` (256 MiB, 11 million
                                        vertices)
the arrays a project names, together    :data:`MAX_ARRAYS_BYTES` (512 MiB)
======================================  ====================================================

A real project is far below them (a 100 000-triangle surface is 5 MB of arrays, its
``project.json`` a few hundred kB).  Every refusal is an :class:`ArchiveError` whose message
names the member and the problem; :mod:`app.project.files` adds the file's name.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import shutil
import stat
import struct
import tempfile
import zipfile
import zlib
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import IO, Any

import numpy as np

__all__ = [
    "MAX_ARRAYS_BYTES",
    "MAX_ARRAY_BYTES",
    "MAX_DEFLATE_RATIO",
    "MAX_DIRECTORY_BYTES",
    "MAX_JSON_BYTES",
    "MAX_JSON_DEPTH",
    "MAX_JSON_VALUES",
    "ArchiveError",
    "open_archive",
    "read_arrays",
    "read_json",
]

MiB = 1 << 20

MAX_JSON_BYTES = 16 * MiB
MAX_JSON_VALUES = 2_000_000  # every number, text, list and object counts once
MAX_JSON_DEPTH = 64  # lists and objects inside each other; a project needs about 8
MAX_ARRAY_BYTES = 256 * MiB
MAX_ARRAYS_BYTES = 512 * MiB
MAX_DIRECTORY_BYTES = 1 * MiB  # about 10 000 entries: a project has 2, its arrays.npz ~50
# Deflate cannot shrink data by more than 1032:1, so a member that claims more is lying.
MAX_DEFLATE_RATIO = 1100
_INT64 = 2**63 - 1
_COPY_CHUNK = 1 * MiB

_EOCD = struct.Struct("<4s4H2LH")  # end of central directory record
_EOCD_SIGNATURE = b"PK\x05\x06"
_ZIP64_LOCATOR = struct.Struct("<4sLQL")
_ZIP64_LOCATOR_SIGNATURE = b"PK\x06\x07"
_ZIP64_EOCD = struct.Struct("<4sQ2H2L4Q")
_ZIP64_EOCD_SIGNATURE = b"PK\x06\x06"
_LOCAL_HEADER = struct.Struct("<4s2B4HL2L2H")
_LOCAL_HEADER_SIGNATURE = b"PK\x03\x04"

# What zipfile, zlib and numpy raise for a damaged archive, member or .npy header.
_DAMAGE = (zipfile.BadZipFile, zipfile.LargeZipFile, zlib.error, EOFError, OSError, ValueError)


class ArchiveError(Exception):
    """A project zip is refused; the message names the member and the problem, not the file."""


def _size(n: int) -> str:
    for unit, scale in (("GiB", 1 << 30), ("MiB", MiB), ("kiB", 1 << 10)):
        if n >= scale:
            return f"{n / scale:.1f} {unit}"
    return f"{n} bytes"


def _beyond(n: int, limit: int) -> str:
    """``n`` against its ``limit``, in bytes when rounding would make them look equal."""
    size = _size(n) if _size(n) != _size(limit) else f"{n} bytes"
    return f"{size}; a project holds at most {_size(limit)}"


# --------------------------------------------------------------------------------------------
# The file and its directory
# --------------------------------------------------------------------------------------------


def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "is a folder, not a project file"
    if stat.S_ISFIFO(mode):
        return "is a named pipe, not a project file"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "is a device, not a project file"
    if stat.S_ISSOCK(mode):
        return "is a socket, not a project file"
    return "is not a regular file"


def _open_regular_file(path: Path) -> IO[bytes]:
    """``path`` opened for reading when it is (or links to) a regular file."""
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        raise ArchiveError("no such file") from None
    except OSError as exc:
        raise ArchiveError(f"cannot be read ({exc.strerror or exc})") from None
    except ValueError:  # a NUL character in the name
        raise ArchiveError("cannot be read (the name is not a valid path)") from None
    if not stat.S_ISREG(mode):
        raise ArchiveError(_kind(mode))
    # Non-blocking, so that a file swapped for a named pipe since the stat cannot hang the
    # open; the descriptor is checked again before anything is read.
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOCTTY", 0))
    except OSError as exc:
        raise ArchiveError(f"cannot be read ({exc.strerror or exc})") from None
    mode = os.fstat(fd).st_mode
    if not stat.S_ISREG(mode):
        os.close(fd)
        raise ArchiveError(_kind(mode))
    os.set_blocking(fd, True)
    return os.fdopen(fd, "rb")


def _check_directory(file: IO[bytes], size: int, what: str) -> None:
    """Refuse a zip whose central directory is larger than :data:`MAX_DIRECTORY_BYTES`.

    zipfile reads the whole directory into memory and keeps a record of every entry, so a
    file of a few hundred MB of tiny entries would cost gigabytes; the size is read from
    the end record (or its zip64 twin) the way zipfile finds it.  A file without an end
    record is left for zipfile to call damaged.
    """
    tail_size = min(size, _EOCD.size + 0xFFFF)  # the record and the longest comment
    file.seek(size - tail_size)
    tail = file.read(tail_size)
    at = tail.rfind(_EOCD_SIGNATURE)
    if at < 0 or at + _EOCD.size > len(tail):
        return
    entries, directory_size = _EOCD.unpack_from(tail, at)[4:6]
    record_at = size - tail_size + at
    locator_at = record_at - _ZIP64_LOCATOR.size
    if locator_at >= _ZIP64_EOCD.size:
        file.seek(locator_at)
        locator = file.read(_ZIP64_LOCATOR.size)
        if locator[:4] == _ZIP64_LOCATOR_SIGNATURE:
            file.seek(locator_at - _ZIP64_EOCD.size)
            record = file.read(_ZIP64_EOCD.size)
            if len(record) == _ZIP64_EOCD.size and record[:4] == _ZIP64_EOCD_SIGNATURE:
                entries, directory_size = _ZIP64_EOCD.unpack(record)[7:9]
    if directory_size > MAX_DIRECTORY_BYTES:
        raise ArchiveError(
            f"{what} lists too many entries ({entries} in a directory of "
            f"{_size(directory_size)}; a project's directories hold at most "
            f"{_size(MAX_DIRECTORY_BYTES)})"
        )


def _open_zip(file: IO[bytes], size: int, what: str, not_zip: str) -> zipfile.ZipFile:
    _check_directory(file, size, what)
    try:
        return zipfile.ZipFile(file)
    except (*_DAMAGE, struct.error):
        raise ArchiveError(not_zip) from None


@contextlib.contextmanager
def open_archive(path: str | os.PathLike) -> Iterator[zipfile.ZipFile]:
    """The project zip at ``path``, open for reading, its directory within limits.

    Raises
    ------
    ArchiveError
        The file is missing, not a regular file, unreadable, not a zip archive, or has a
        directory too large for a project.
    """
    with _open_regular_file(Path(path)) as file:
        size = os.fstat(file.fileno()).st_size
        not_zip = "not a planarlines project (not a zip archive, or a damaged one)"
        with _open_zip(file, size, "the project", not_zip) as archive:
            yield archive


def _check_member(info: zipfile.ZipInfo, what: str, limit: int | None) -> None:
    """Refuse a member from what the directory says of it, before it is inflated."""
    if info.flag_bits & 0x1:
        raise ArchiveError(f"{what} is encrypted")
    if info.compress_type not in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED):
        raise ArchiveError(
            f"{what} is compressed with a method planarlines does not read "
            f"({info.compress_type}; projects use deflate)"
        )
    if limit is not None and info.file_size > limit:
        raise ArchiveError(f"{what} is too large ({_beyond(info.file_size, limit)})")
    if info.compress_type == zipfile.ZIP_STORED and info.compress_size != info.file_size:
        raise ArchiveError(f"{what} is damaged (stored, but its two sizes differ)")
    if info.file_size > MAX_DEFLATE_RATIO * max(info.compress_size, 1):
        raise ArchiveError(
            f"{what} is damaged (it claims {_size(info.file_size)} from "
            f"{_size(info.compress_size)}, more than deflate can hold)"
        )


# --------------------------------------------------------------------------------------------
# project.json
# --------------------------------------------------------------------------------------------


class _JSONRefused(Exception):
    pass


def _parse_int(text: str) -> int:
    # Checked on the text first: converting a million digits is itself slow.
    digits = len(text) - text.startswith("-")
    if digits > 19 or abs(value := int(text)) > _INT64:
        raise _JSONRefused(f"an integer out of range ({digits} digits; a project's fit in 64 bits)")
    return value


def _walk(document: Any) -> set[str]:
    """Check the depth and the number of values of a parsed document; its text values."""
    texts: set[str] = set()
    stack: list[tuple[Any, int]] = [(document, 1)]
    count = 0
    while stack:
        value, depth = stack.pop()
        count += 1
        if count > MAX_JSON_VALUES:
            raise _JSONRefused(f"more than {MAX_JSON_VALUES} values")
        if isinstance(value, dict | list):
            if depth > MAX_JSON_DEPTH:
                raise _JSONRefused(f"lists and objects nested more than {MAX_JSON_DEPTH} deep")
            items: Iterable[Any] = value.values() if isinstance(value, dict) else value
            stack.extend((item, depth + 1) for item in items)
        elif isinstance(value, str):
            texts.add(value)
    return texts


def read_json(archive: zipfile.ZipFile, name: str) -> tuple[dict[str, Any], set[str]]:
    """The JSON object of member ``name`` and the set of its text values (array names).

    Raises
    ------
    ArchiveError
        The member is too large, damaged, not UTF-8 JSON, not an object, nested too deeply,
        has too many values or an integer outside int64.  ``NaN`` and ``Infinity`` are read
        (a file may hold them in a solver report); the fields they must not be in are
        checked where they are read.
    """
    info = archive.getinfo(name)
    _check_member(info, name, MAX_JSON_BYTES)
    try:
        data = archive.read(info)
    except _DAMAGE as exc:
        raise ArchiveError(f"{name} is damaged ({exc})") from None
    try:
        document = json.loads(data.decode("utf-8"), parse_int=_parse_int)
        if not isinstance(document, dict):
            raise ArchiveError(
                f"{name} is damaged (expected an object, got {type(document).__name__})"
            )
        texts = _walk(document)
    except UnicodeDecodeError as exc:
        raise ArchiveError(f"{name} is damaged (not UTF-8 text at byte {exc.start})") from None
    except json.JSONDecodeError as exc:
        raise ArchiveError(
            f"{name} is damaged ({exc.msg} at line {exc.lineno}, column {exc.colno})"
        ) from None
    except RecursionError:
        raise ArchiveError(
            f"{name} is refused (lists and objects nested more than {MAX_JSON_DEPTH} deep)"
        ) from None
    except _JSONRefused as exc:
        raise ArchiveError(f"{name} is refused ({exc})") from None
    return document, texts


# --------------------------------------------------------------------------------------------
# arrays.npz
# --------------------------------------------------------------------------------------------


class _Window(io.RawIOBase):
    """Bytes ``[start, start + size)`` of a file as a seekable read-only file (a stored member).

    A stored ``arrays.npz`` is opened through this rather than through zipfile, whose
    members seek by reading forward: the npz directory at its end would otherwise be
    reached by reading every array before it, the unnamed ones too.
    """

    def __init__(self, file: IO[bytes], start: int, size: int):
        self._file, self._start, self._size, self._position = file, start, size, 0

    def readable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return True

    def tell(self) -> int:
        return self._position

    def seek(self, offset: int, whence: int = os.SEEK_SET) -> int:
        base = {os.SEEK_SET: 0, os.SEEK_CUR: self._position, os.SEEK_END: self._size}[whence]
        self._position = max(0, base + offset)
        return self._position

    def readinto(self, buffer) -> int:
        n = min(len(buffer), self._size - self._position)
        if n <= 0:
            return 0
        self._file.seek(self._start + self._position)
        data = self._file.read(n)
        buffer[: len(data)] = data
        self._position += len(data)
        return len(data)


@contextlib.contextmanager
def _container(archive: zipfile.ZipFile, info: zipfile.ZipInfo) -> Iterator[IO[bytes]]:
    """The member ``info`` (itself a zip) as a seekable file, inflating nothing it holds."""
    name = info.filename
    stored = info.compress_type == zipfile.ZIP_STORED  # what planarlines writes
    # A deflated one (a project zipped by hand) is inflated to a temporary file, all of it:
    # its directory comes last.  So it must be within the limit of all arrays together.
    _check_member(info, name, None if stored else MAX_ARRAYS_BYTES + MAX_DIRECTORY_BYTES)
    file = archive.fp
    assert file is not None
    if stored:
        file.seek(info.header_offset)
        header = file.read(_LOCAL_HEADER.size)
        if len(header) != _LOCAL_HEADER.size or header[:4] != _LOCAL_HEADER_SIGNATURE:
            raise ArchiveError(f"{name} is damaged (its local header is missing)")
        name_length, extra_length = _LOCAL_HEADER.unpack(header)[-2:]
        start = info.header_offset + _LOCAL_HEADER.size + name_length + extra_length
        if start + info.compress_size > os.fstat(file.fileno()).st_size:
            raise ArchiveError(f"{name} is damaged (the file ends inside it)")
        yield _Window(file, start, info.compress_size)
        return
    with tempfile.TemporaryFile() as copy:
        try:
            with archive.open(info) as member:
                shutil.copyfileobj(member, copy, _COPY_CHUNK)
        except _DAMAGE as exc:
            raise ArchiveError(f"{name} is damaged ({exc})") from None
        yield copy


def _npy_header(npz: zipfile.ZipFile, info: zipfile.ZipInfo, what: str) -> None:
    """Refuse a ``.npy`` member whose header does not announce exactly the bytes it holds."""
    with npz.open(info) as member:
        version = np.lib.format.read_magic(member)
        if version == (1, 0):
            shape, _, dtype = np.lib.format.read_array_header_1_0(member)
        elif version == (2, 0):
            shape, _, dtype = np.lib.format.read_array_header_2_0(member)
        else:
            raise ArchiveError(f"{what} is in a .npy format planarlines does not read {version}")
        header_size = member.tell()
    if dtype.hasobject:
        raise ArchiveError(f"{what} holds Python objects, not numbers")
    if any(n < 0 for n in shape):
        raise ArchiveError(f"{what} is damaged (its shape {shape} has a negative length)")
    data_size = math.prod(shape) * dtype.itemsize
    if header_size + data_size != info.file_size:
        raise ArchiveError(
            f"{what} is damaged (its header announces {data_size} bytes of data, "
            f"it holds {info.file_size - header_size})"
        )


def read_arrays(
    archive: zipfile.ZipFile, name: str, wanted: Iterable[str]
) -> dict[str, np.ndarray]:
    """The arrays named in ``wanted`` that the ``.npz`` member ``name`` holds.

    Arrays the npz holds but ``wanted`` does not name are never inflated; a name in
    ``wanted`` that the npz does not hold is left out (the reader of the document reports
    it missing).

    Raises
    ------
    ArchiveError
        The npz is damaged, one of the wanted arrays is too large or damaged, holds objects,
        or the wanted arrays together are larger than :data:`MAX_ARRAYS_BYTES`.
    """
    with _container(archive, archive.getinfo(name)) as file:
        file.seek(0, os.SEEK_END)
        size = file.tell()
        with _open_zip(file, size, name, f"{name} is damaged (not a zip archive)") as npz:
            members = {
                info.filename.removesuffix(".npy"): info for info in npz.infolist()
            }  # as np.load names them
            chosen = {key: members[key] for key in sorted(set(wanted)) if key in members}
            total = 0
            for key, info in chosen.items():
                _check_member(info, f"the array '{key}' in {name}", MAX_ARRAY_BYTES)
                total += info.file_size
            if total > MAX_ARRAYS_BYTES:
                raise ArchiveError(
                    f"the arrays in {name} are too large together "
                    f"({_beyond(total, MAX_ARRAYS_BYTES)})"
                )
            arrays = {}
            for key, info in chosen.items():
                what = f"the array '{key}' in {name}"
                try:
                    _npy_header(npz, info, what)
                    with npz.open(info) as member:
                        arrays[key] = np.lib.format.read_array(member, allow_pickle=False)
                except _DAMAGE as exc:
                    raise ArchiveError(f"{what} is damaged ({exc})") from None
    return arrays
