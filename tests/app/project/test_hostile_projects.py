"""Hostile project and autosave files: refused with a ProjectError, promptly and in little memory.

Zip bombs (real ones, and members whose directory declares gigabytes), unnamed huge arrays,
symlinks to devices, named pipes, numbers out of range, deep nesting; and a recovery folder
holding such files, which must never stop the window from starting.
"""

from __future__ import annotations

import io
import json
import logging
import math
import os
import struct
import subprocess
import sys
import threading
import zipfile
from datetime import datetime, timedelta, timezone
from pathlib import Path

import numpy as np
import pytest

from app.project import archive as archive_module
from app.project.autosave import (
    DAMAGED_FOLDER,
    Autosaver,
    find_recovery,
    recovery_dir,
    scan_recovery,
)
from app.project.files import ProjectError, load_project, read_raw, save_project, write_raw
from app.project.state import ProjectState

DATA = Path(__file__).resolve().parents[2] / "data"
ROOT = Path(__file__).resolve().parents[3]
MiB = 1 << 20


@pytest.fixture
def good(tmp_path) -> Path:
    """A project with every field set (the schema-1 golden file, saved afresh)."""
    return save_project(tmp_path / "good.plproj", load_project(DATA / "project_v1.plproj"))


def _members(path: Path) -> dict[str, bytes]:
    with zipfile.ZipFile(path) as archive:
        return {name: archive.read(name) for name in archive.namelist()}


def _zip(path: Path, members: dict[str, bytes], *, deflated=("project.json",)) -> Path:
    with zipfile.ZipFile(path, "w") as archive:
        for name, data in members.items():
            method = zipfile.ZIP_DEFLATED if name in deflated else zipfile.ZIP_STORED
            archive.writestr(name, data, compress_type=method)
    return path


def _with_json(good: Path, target: Path, text: str) -> Path:
    return _zip(target, {**_members(good), "project.json": text.encode("utf-8")})


def _directory_entry(data: bytes, name: str) -> int:
    """Where the central directory entry of member ``name`` starts in zip bytes."""
    at = data.find(b"PK\x01\x02")
    while at >= 0:
        name_length = struct.unpack_from("<H", data, at + 28)[0]
        if data[at + 46 : at + 46 + name_length] == name.encode():
            return at
        at = data.find(b"PK\x01\x02", at + 46)
    raise AssertionError(f"no {name} in the directory")


def _declare_size(data: bytes, name: str, size: int) -> bytes:
    """Zip bytes whose central directory says member ``name`` inflates to ``size`` bytes."""
    out = bytearray(data)
    struct.pack_into("<L", out, _directory_entry(data, name) + 24, size)
    return bytes(out)


def _refused(path: Path, expected: str) -> str:
    with pytest.raises(ProjectError) as info:
        load_project(path)
    message = str(info.value)
    assert expected in message and path.name in message, message
    return message


def _in_a_thread(call, *, fifos=(), timeout=5.0):
    """``call()``'s result or exception; fails (instead of hanging) if it does not return.

    A thread stuck opening a named pipe is released by opening the pipe for writing.
    """
    outcome: dict = {}

    def run():
        try:
            outcome["result"] = call()
        except Exception as exc:
            outcome["error"] = exc

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    thread.join(timeout)
    if thread.is_alive():
        for fifo in fifos:
            try:
                os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))
            except OSError:
                pass
        thread.join(timeout)
        pytest.fail(f"still running after {timeout} s (blocked on a named pipe?)")
    return outcome


# ------------------------------------------------------------------------------------------
# Zip bombs and members larger than a project holds
# ------------------------------------------------------------------------------------------


def test_a_real_zip_bomb_project_json_is_refused_from_the_directory(good, tmp_path, monkeypatch):
    path = tmp_path / "bomb.plproj"
    members = _members(good)
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=1) as zout:
        with zout.open("project.json", "w", force_zip64=True) as member:
            member.write(b'{"format": "planarlines-project", "history": [')
            chunk = b"[0]," * (MiB // 4)
            for _ in range(160):  # 160 MiB that deflate to well under 1 MiB
                member.write(chunk)
            member.write(b"[0]]}")
        zout.writestr("arrays.npz", members["arrays.npz"], compress_type=zipfile.ZIP_STORED)
    assert path.stat().st_size < 2 * MiB

    inflated = []
    original_read = zipfile.ZipFile.read
    monkeypatch.setattr(
        zipfile.ZipFile,
        "read",
        lambda self, name, pwd=None: inflated.append(name) or original_read(self, name, pwd),
    )
    _refused(path, "project.json is too large (160.0 MiB; a project holds at most 16.0 MiB)")
    assert inflated == []


def test_a_project_json_declaring_gigabytes_is_refused(good, tmp_path):
    path = tmp_path / "declared.plproj"
    path.write_bytes(_declare_size(good.read_bytes(), "project.json", 0xFFFF_FFF0))
    _refused(path, "project.json is too large (4.0 GiB")


def test_a_member_claiming_more_than_deflate_can_hold_is_refused(good, tmp_path):
    path = tmp_path / "ratio.plproj"
    path.write_bytes(_declare_size(good.read_bytes(), "project.json", 10 * MiB))  # from ~600 B
    _refused(path, "more than deflate can hold")


def _npz_with(arrays: dict[str, np.ndarray], extra: dict[str, bytes]) -> bytes:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_DEFLATED) as npz:
        for name, array in arrays.items():
            with npz.open(name + ".npy", "w") as member:
                np.lib.format.write_array(member, array, allow_pickle=False)
        for name, data in extra.items():
            npz.writestr(name, data)
    return buffer.getvalue()


def test_an_unnamed_array_declaring_gigabytes_is_never_inflated(good, tmp_path, monkeypatch):
    arrays = read_raw(good)[1]
    junk = np.zeros(1000)
    buffer = io.BytesIO()
    np.lib.format.write_array(buffer, junk)
    npz = _npz_with(arrays, {"junk.npy": buffer.getvalue()})
    npz = _declare_size(npz, "junk.npy", 0xFFFF_FFF0)  # "2.4 GB" and more
    path = _zip(tmp_path / "junk.plproj", {**_members(good), "arrays.npz": npz})

    opened = []
    original_open = zipfile.ZipFile.open

    def spy(self, name, *args, **kwargs):
        opened.append(getattr(name, "filename", name))
        return original_open(self, name, *args, **kwargs)

    monkeypatch.setattr(zipfile.ZipFile, "open", spy)
    assert load_project(path) == load_project(good)
    assert "junk.npy" not in opened
    assert {f"{name}.npy" for name in arrays} <= set(opened)


def test_an_unnamed_huge_array_costs_no_memory(good, tmp_path):
    """In a fresh interpreter, the peak memory of loading a project whose arrays.npz holds an
    unnamed array of 288 MiB (as zeros: a few hundred kB on disk) grows by far less."""
    inner = tmp_path / "arrays.npz"
    with zipfile.ZipFile(inner, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=1) as npz:
        for name, array in read_raw(good)[1].items():
            with npz.open(name + ".npy", "w") as member:
                np.lib.format.write_array(member, array, allow_pickle=False)
        count = 288 * MiB // 8
        with npz.open("unnamed.npy", "w", force_zip64=True) as member:
            header = {"descr": "<f8", "fortran_order": False, "shape": (count,)}
            np.lib.format.write_array_header_1_0(member, header)
            chunk = bytes(4 * MiB)
            for _ in range(count * 8 // len(chunk)):
                member.write(chunk)
    path = tmp_path / "unnamed.plproj"
    with zipfile.ZipFile(path, "w") as zout:
        zout.writestr("project.json", _members(good)["project.json"])
        zout.write(inner, "arrays.npz", compress_type=zipfile.ZIP_STORED)
    assert path.stat().st_size < 4 * MiB

    script = (
        "import resource, sys\n"
        "from app.project.files import load_project\n"
        "before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss\n"
        "state = load_project(sys.argv[1])\n"
        "after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss\n"
        "print((after - before) // 1024)\n"  # kB -> MiB
    )
    result = subprocess.run(
        [sys.executable, "-c", script, str(path)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    assert int(result.stdout.strip()) < 64, result.stdout


def test_named_arrays_beyond_the_limits_are_refused(good, tmp_path, monkeypatch):
    largest = max(len(data) for data in _npy_members(good).values())
    monkeypatch.setattr(archive_module, "MAX_ARRAY_BYTES", largest - 1)
    _refused(good, "is too large")
    monkeypatch.setattr(archive_module, "MAX_ARRAY_BYTES", largest)
    monkeypatch.setattr(archive_module, "MAX_ARRAYS_BYTES", 2 * largest)
    _refused(good, "the arrays in arrays.npz are too large together")


def _npy_members(path: Path) -> dict[str, bytes]:
    with zipfile.ZipFile(io.BytesIO(_members(path)["arrays.npz"])) as npz:
        return {name: npz.read(name) for name in npz.namelist()}


def test_an_npy_header_announcing_more_than_its_member_is_refused(good, tmp_path):
    arrays = read_raw(good)[1]
    buffer = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        buffer, {"descr": "<f8", "fortran_order": False, "shape": (10**12, 3)}
    )
    buffer.write(arrays["mesh.vertices"].tobytes())
    others = {k: v for k, v in arrays.items() if k != "mesh.vertices"}
    npz = _npz_with(others, {"mesh.vertices.npy": buffer.getvalue()})
    path = _zip(tmp_path / "header.plproj", {**_members(good), "arrays.npz": npz})
    _refused(path, "the array 'mesh.vertices' in arrays.npz is damaged (its header announces")


def test_a_zip_with_a_huge_directory_is_refused_before_it_is_parsed(good, monkeypatch):
    monkeypatch.setattr(archive_module, "MAX_DIRECTORY_BYTES", 100)
    _refused(good, "lists too many entries")


def test_other_compression_methods_and_encryption_are_refused(good, tmp_path):
    members = _members(good)
    path = tmp_path / "bzip2.plproj"
    with zipfile.ZipFile(path, "w") as zout:
        zout.writestr("project.json", members["project.json"], compress_type=zipfile.ZIP_BZIP2)
        zout.writestr("arrays.npz", members["arrays.npz"])
    _refused(path, "project.json is compressed with a method planarlines does not read")

    data = bytearray(good.read_bytes())
    data[_directory_entry(bytes(data), "project.json") + 8] |= 0x1  # "encrypted"
    path = tmp_path / "encrypted.plproj"
    path.write_bytes(bytes(data))
    _refused(path, "project.json is encrypted")


def test_a_hand_zipped_project_with_a_deflated_arrays_npz_still_opens(good, tmp_path):
    path = _zip(
        tmp_path / "by-hand.plproj", _members(good), deflated=("project.json", "arrays.npz")
    )
    assert load_project(path) == load_project(good)


def test_the_golden_files_read_only_their_arrays():
    assert set(read_raw(DATA / "project_v0.plproj")[1]) == {
        "surface_vertices",
        "surface_faces",
        "quad_vertices",
        "quad_faces",
        "fixed",
    }
    load_project(DATA / "project_v0.plproj")
    load_project(DATA / "project_v1.plproj")


# ------------------------------------------------------------------------------------------
# What is not a regular file
# ------------------------------------------------------------------------------------------


def test_a_symlink_to_dev_zero_is_refused(tmp_path):
    link = tmp_path / "zero.plproj"
    link.symlink_to("/dev/zero")
    _refused(link, "is a device, not a project file")


def test_a_symlink_to_a_project_is_followed(good, tmp_path):
    link = tmp_path / "link.plproj"
    link.symlink_to(good)
    assert load_project(link) == load_project(good)


def test_a_named_pipe_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "pipe.plproj"
    os.mkfifo(fifo)
    outcome = _in_a_thread(lambda: load_project(fifo), fifos=[fifo])
    assert isinstance(outcome.get("error"), ProjectError), outcome
    assert "is a named pipe, not a project file" in str(outcome["error"])


def test_a_folder_is_still_called_a_folder(tmp_path):
    (tmp_path / "dir.plproj").mkdir()
    _refused(tmp_path / "dir.plproj", "is a folder, not a project file")


# ------------------------------------------------------------------------------------------
# Numbers, shapes and nesting in project.json
# ------------------------------------------------------------------------------------------


def _document(good: Path) -> dict:
    return read_raw(good)[0]


@pytest.mark.parametrize(
    ("edit", "expected"),
    [
        (lambda d: d["picks"].append([int("9" * 400), 0.5]), "an integer out of range (400 digits"),
        (lambda d: d["weights"].update(pp=-int("7" * 400)), "an integer out of range (400 digits"),
        (lambda d: d["options"].update(iterations=2**63), "an integer out of range (19 digits"),
        (lambda d: d.update(history=[{"n": int("1" * 4000)}]), "out of range (4000 digits"),
        (
            lambda d: d["camera"].update(position=[1.0, 2.0]),
            "camera position must be a list of 3 numbers, got 2 entries",
        ),
        (
            lambda d: d["camera"].update(view_up="123"),
            "camera view_up must be a list of 3 numbers, got str",
        ),
        (lambda d: d["camera"].pop("focal_point"), "'camera' needs position, focal_point"),
        (
            lambda d: d["camera"].update(focal_point=[0.0, float("nan"), 0.0]),
            "camera focal_point[1] must be a finite number, got nan",
        ),
        (lambda d: d["picks"].append([float("nan"), 0.1]), "pick 2 d must be a finite number"),
        (lambda d: d["weights"].update(fair=float("inf")), "weight 'fair' must be a finite"),
        (
            lambda d: d["options"].update(damping=float("-inf")),
            "options.damping must be a finite number",
        ),
        (lambda d: d["picks"].append([[0.0] * 100_000, 0.1]), "pick 2 d must be a finite"),
        (lambda d: d.update(picks=[[0.0, 1.5]] * 20_000), "20,000 picks, more than the 1,000"),
        (lambda d: d["options"].update(n_planes=10**6), "options.n_planes must be from 1 to 5,000"),
        (
            lambda d: d["options"].update(iterations=10**9),
            "options.iterations must be from 1 to 100,000",
        ),
    ],
)
def test_numbers_out_of_range_give_project_errors(good, tmp_path, edit, expected):
    document = _document(good)
    edit(document)
    path = _with_json(good, tmp_path / "numbers.plproj", json.dumps(document))
    message = _refused(path, expected)
    assert len(message) <= 400  # a message quoting a huge value is cut short


SECTORS = {
    "kind": "sectors",
    "centre": [1.0, 2.0],
    "angles": [0.0, 2.0, 4.0],
    "stride": 10,
    "pieces": 1,
}


@pytest.mark.parametrize(
    ("change", "expected"),
    [
        ({"kind": "spiral"}, "'sectors' or 'pencil', not 'spiral'"),
        ({"centre": [1.0]}, "one finite point X Y"),
        ({"centre": "here"}, "options.sectors.centre must be a list of numbers"),
        ({"angles": [0.0, 1.0]}, "3 to 96 finite ray angles, got 2"),
        ({"angles": [0.0, 3.0, 2.0]}, "must increase within one turn"),
        ({"angles": [0.0, 3.0, 7.0]}, "must increase within one turn"),
        ({"stride": 0}, "options.sectors.stride must be a whole number from 1"),
        ({"pieces": 2.5}, "options.sectors.pieces must be a whole number"),
    ],
)
def test_a_bad_sector_layout_gives_a_project_error(good, tmp_path, change, expected):
    document = _document(good)
    document["options"]["sectors"] = {**SECTORS, **change}
    path = _with_json(good, tmp_path / "sectors.plproj", json.dumps(document))
    _refused(path, expected)


@pytest.mark.parametrize(
    ("change", "expected"),
    [
        ({"singularity": [1.0]}, "options.singularity must be one finite point [x, y]"),
        ({"singularity": "centre"}, "options.singularity must be one finite point [x, y]"),
        ({"sector_layout": "13"}, "options.sector_layout must be one of auto, sectors, 3,"),
        ({"pieces": 0}, "options.pieces must be a whole number from 1 to 50"),
    ],
)
def test_bad_sector_options_give_a_project_error(good, tmp_path, change, expected):
    document = _document(good)
    document["options"].update(change)
    path = _with_json(good, tmp_path / "sectors.plproj", json.dumps(document))
    _refused(path, expected)


def test_a_sector_layout_loads(good, tmp_path):
    document = _document(good)
    document["options"]["sectors"] = SECTORS
    path = _with_json(good, tmp_path / "sectors.plproj", json.dumps(document))
    assert load_project(path).options["sectors"] == SECTORS


def test_an_integer_longer_than_python_converts_is_refused(good, tmp_path):
    text = json.dumps(_document(good))[:-1] + ', "n": ' + "9" * 100_000 + "}"
    path = _with_json(good, tmp_path / "digits.plproj", text)
    _refused(path, "an integer out of range (100000 digits")


def test_nan_in_a_solver_report_is_kept(good, tmp_path):
    """Saves write NaN (``allow_nan``), and a report may hold one; it is not refused."""
    document = _document(good)
    document["history"] = [{"energy": float("nan"), "iterations": 3}]
    path = _with_json(good, tmp_path / "report.plproj", json.dumps(document))
    state = load_project(path)
    assert state.history[0]["iterations"] == 3 and math.isnan(state.history[0]["energy"])


def test_a_two_element_camera_in_a_schema_0_file_is_refused(tmp_path):
    document, arrays = read_raw(DATA / "project_v0.plproj")
    path = write_raw(tmp_path / "v0.plproj", {**document, "camera": [[1, 2, 3], [0, 0, 0]]}, arrays)
    _refused(path, "'camera' must be [position, focal_point, view_up], got 2 entries")


@pytest.mark.parametrize("depth", [65, 5_000, 200_000])
def test_deep_nesting_is_refused(good, tmp_path, depth):
    text = json.dumps(_document(good))[:-1] + ', "history": ' + "[" * depth + "]" * depth + "}"
    path = _with_json(good, tmp_path / "deep.plproj", text)
    _refused(path, "project.json is refused (lists and objects nested more than 64 deep)")


def test_nesting_within_the_limit_is_read(good, tmp_path):
    document = _document(good)
    document["history"] = [{"deep": json.loads("[" * 50 + "]" * 50)}]
    path = _with_json(good, tmp_path / "nested.plproj", json.dumps(document))
    assert len(load_project(path).history) == 1


def test_too_many_values_are_refused(good, tmp_path, monkeypatch):
    monkeypatch.setattr(archive_module, "MAX_JSON_VALUES", 1000)
    document = _document(good)
    document["history"] = [{"e": k} for k in range(1000)]
    path = _with_json(good, tmp_path / "many.plproj", json.dumps(document))
    _refused(path, "project.json is refused (more than 1000 values)")


# ------------------------------------------------------------------------------------------
# The recovery folder at start
# ------------------------------------------------------------------------------------------


def _autosave(folder: Path, name: str, state: ProjectState, saved_at: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    extra = {"autosave": {"original": None, "saved_at": saved_at}}
    return save_project(folder / f"{name}.autosave", state, extra=extra)


def test_aware_and_naive_times_are_compared_in_utc():
    folder = recovery_dir()
    aware = datetime(2024, 5, 1, 12, 0, tzinfo=timezone(timedelta(hours=2)))
    naive = datetime(2024, 5, 1, 11, 0)  # local time, as datetime.astimezone takes it
    a = _autosave(folder, "aware", ProjectState(name="aware"), aware.isoformat())
    n = _autosave(folder, "naive", ProjectState(name="naive"), naive.isoformat())

    scan = scan_recovery()

    assert scan.set_aside == ()
    assert {r.path for r in scan.offers} == {a, n}
    times = {r.name: r.saved_at for r in scan.offers}
    assert times["aware"] == aware and times["aware"].tzinfo == timezone.utc
    assert times["naive"] == naive.astimezone(timezone.utc)
    assert [r.saved_at for r in scan.offers] == sorted(times.values(), reverse=True)


def _damaged_folder(folder: Path) -> dict[str, Path]:
    """A recovery folder holding one good autosave and one of each kind of damage."""
    folder.mkdir(parents=True, exist_ok=True)
    bad = {}
    state = ProjectState(name="nested")
    now = datetime.now(timezone.utc).isoformat()
    readable = _autosave(folder.parent, "readable", state, now)
    depth = 100_000
    text = json.dumps(read_raw(readable)[0])[:-1]
    text += ', "history": ' + "[" * depth + "]" * depth + "}"
    bad["nested"] = _with_json(readable, folder / "nested.autosave", text)
    bad["garbage"] = folder / "garbage.autosave"
    bad["garbage"].write_bytes(bytes(range(256)) * 10)
    bad["fifo"] = folder / "fifo.autosave"
    os.mkfifo(bad["fifo"])
    bad["zero"] = folder / "zero.autosave"
    bad["zero"].symlink_to("/dev/zero")
    return bad


def test_damaged_autosaves_are_set_aside_and_the_good_one_is_offered(caplog):
    folder = recovery_dir()
    good = Autosaver().save(ProjectState(name="good work"))
    bad = _damaged_folder(folder)

    with caplog.at_level(logging.WARNING, logger="app.project.autosave"):
        outcome = _in_a_thread(scan_recovery, fifos=[bad["fifo"]])
    scan = outcome["result"]

    assert [r.path for r in scan.offers] == [good]
    assert len(scan.set_aside) == len(bad)
    damaged = folder / DAMAGED_FOLDER
    for name, path in bad.items():
        assert not path.exists() and not path.is_symlink(), name
        assert (damaged / path.name).is_symlink() or (damaged / path.name).exists(), name
        assert any(path.name in message for message in scan.set_aside), name
    assert "nested more than 64 deep" in " ".join(scan.set_aside)
    assert "is a named pipe" in " ".join(scan.set_aside)
    assert "is a device" in " ".join(scan.set_aside)
    assert f"{len(bad)} damaged autosaves were set aside" in scan.notice
    assert len([r for r in caplog.records if "set aside" in r.getMessage()]) == len(bad)
    # The next start finds only the good one, and says nothing.
    again = scan_recovery()
    assert [r.path for r in again.offers] == [good] and again.notice == ""
    assert load_project(good).name == "good work"


def test_a_second_damaged_autosave_of_the_same_name_does_not_overwrite_the_first():
    folder = recovery_dir()
    folder.mkdir(parents=True)
    for n in range(2):
        (folder / "junk.autosave").write_bytes(b"junk %d" % n)
        assert find_recovery() == []
    damaged = folder / DAMAGED_FOLDER
    assert (damaged / "junk.autosave").read_bytes() == b"junk 0"
    assert (damaged / "junk.autosave.1").read_bytes() == b"junk 1"


def test_without_a_damaged_folder_the_autosave_is_renamed():
    folder = recovery_dir()
    folder.mkdir(parents=True)
    (folder / DAMAGED_FOLDER).write_bytes(b"a file where the folder would go")
    (folder / "junk.autosave").write_bytes(b"junk")
    scan = scan_recovery()
    assert scan.offers == () and "junk.autosave.damaged" in scan.notice
    assert (folder / "junk.autosave.damaged").read_bytes() == b"junk"


@pytest.mark.parametrize(
    "autosave",
    [
        {"original": None},
        {"original": None, "saved_at": 5},
        {"original": None, "saved_at": "yesterday"},
        {"original": 12, "saved_at": "2024-05-01T12:00:00+00:00"},
        {"original": "a\0b", "saved_at": "2024-05-01T12:00:00+00:00"},
        "not an object",
    ],
)
def test_a_bad_autosave_entry_is_set_aside(autosave):
    folder = recovery_dir()
    folder.mkdir(parents=True)
    save_project(folder / "entry.autosave", ProjectState(), extra={"autosave": autosave})
    scan = scan_recovery()
    assert scan.offers == () and len(scan.set_aside) == 1
    assert (folder / DAMAGED_FOLDER / "entry.autosave").exists()


def test_an_autosave_of_a_newer_schema_or_being_written_is_left_alone(good):
    folder = recovery_dir()
    folder.mkdir(parents=True)
    document, arrays = read_raw(good)
    newer = {**document, "schema_version": 99, "autosave": {"saved_at": "2024-05-01T12:00"}}
    write_raw(folder / "newer.autosave", newer, arrays)
    partial = folder / ".draft-1234.autosave.k2j4_x9a.tmp.autosave"
    partial.write_bytes(b"half of a zip")
    scan = scan_recovery()
    assert scan.offers == () and scan.set_aside == ()
    assert (folder / "newer.autosave").exists() and partial.exists()
