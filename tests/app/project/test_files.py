"""Project files: exact round trips, atomic saves, migrations, damaged files, autosave."""

from __future__ import annotations

import copy
import hashlib
import importlib.util
import io
import json
import math
import os
import zipfile
from pathlib import Path

import numpy as np
import pytest

from app.project import files as project_module
from app.project.autosave import Autosaver, find_recovery
from app.project.files import (
    SCHEMA_VERSION,
    ProjectError,
    load_project,
    read_raw,
    save_project,
    state_to_raw,
    write_raw,
)
from app.project.migrations import MIGRATIONS, migrate
from app.project.state import Camera, Forces, Loads, MeshArrays, Planes, ProjectState

DATA = Path(__file__).resolve().parents[2] / "data"


def _golden_module():
    spec = importlib.util.spec_from_file_location("make_golden", DATA / "make_golden.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _fingerprint(path: Path):
    st = path.stat()
    return hashlib.sha256(path.read_bytes()).hexdigest(), st.st_mtime_ns, st.st_size


def random_state(rng, *, n=40, m=30) -> ProjectState:
    """A state with every field set to awkward values: -0.0, subnormals, huge and tiny floats."""
    surface_v = rng.normal(size=(n, 3)) * 10.0
    surface_v[0] = [-0.0, 5e-324, 1.7976931348623157e308]
    quad_v = rng.normal(size=(n, 3))
    quad_v[1, 2] = np.nextafter(1.0, 2.0)
    return ProjectState(
        name="Dach über dem Hof — v2",
        surface=MeshArrays(surface_v, rng.integers(0, n, size=(m, 3))),
        picks=[
            (float(d), float(t))
            for d, t in zip(rng.normal(size=4), rng.uniform(0, math.pi, 4), strict=True)
        ]
        + [(-0.0, 0.1 + 0.2)],
        plane_family=Planes(rng.normal(size=(5, 3)), rng.normal(size=5)),
        general_planes=Planes(np.zeros((0, 3)), np.zeros(0)),
        weights={"pp": 1.0, "pq": float(rng.uniform()), "fair": 1e-4 / 3, "handle": 7.0},
        options={
            "iterations": 17,
            "damping": 1e-9,
            "plane_mode": "horizontal",
            "edge_length": 1 / 3,
            "n_planes": 21,
            "mode": "pp90",
            "faces": "orthogonal",
            "custom_flag": True,
        },
        mesh=MeshArrays(
            quad_v, rng.integers(0, n, size=(m, 4)), grid_ij=rng.integers(-5, 5, size=(n, 2))
        ),
        fixed=rng.integers(0, n, size=6),
        handles={int(i): rng.normal(size=3) for i in rng.choice(n, size=3, replace=False)},
        supports=np.array([n - 1, 0], dtype=np.int64),
        loads=Loads(rng.integers(0, n, size=7), rng.uniform(size=7)),
        forces=Forces(rng.integers(0, n, size=(9, 2)), rng.normal(size=9)),
        camera=Camera(tuple(rng.normal(size=3)), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
        history=[
            {
                "iterations": 3,
                "energies": {"pp": float(rng.uniform())},
                "diverged": False,
                "note": None,
                "nan": float("nan"),
            }
        ],
    )


# ------------------------------------------------------------------------------------------
# Round trip
# ------------------------------------------------------------------------------------------


def test_round_trip_is_exact(tmp_path, rng):
    state = random_state(rng)
    path = save_project(tmp_path / "roof.plproj", state)
    loaded = load_project(path)
    assert loaded == state
    # Bit-identical arrays, dtypes included, and not merely equal in value.
    assert loaded.surface.vertices.dtype == np.float64 and loaded.mesh.faces.dtype == np.int64
    assert loaded.surface.vertices.tobytes() == state.surface.vertices.tobytes()
    assert math.copysign(1.0, loaded.surface.vertices[0, 0]) == -1.0  # -0.0 survived
    assert loaded.picks[-1] == (-0.0, 0.1 + 0.2) and math.copysign(1.0, loaded.picks[-1][0]) == -1.0
    assert list(loaded.handles) == list(state.handles)  # order kept
    assert math.isnan(loaded.history[0]["nan"])


def test_equality_sees_a_one_ulp_change(rng):
    state = random_state(rng)
    other = state.copy()
    assert other == state
    vertices = other.mesh.vertices.copy()
    vertices[3, 1] = np.nextafter(vertices[3, 1], np.inf)
    other.mesh = MeshArrays(vertices, other.mesh.faces, other.mesh.grid_ij)
    assert other != state


def test_minimal_state_round_trips(tmp_path):
    state = ProjectState()
    assert load_project(save_project(tmp_path / "empty.plproj", state)) == state


def test_same_state_gives_same_bytes(tmp_path, rng):
    state = random_state(rng)
    a = save_project(tmp_path / "a.plproj", state).read_bytes()
    b = save_project(tmp_path / "b.plproj", state.copy()).read_bytes()
    assert a == b


def test_numpy_scalars_in_history_are_stored_as_numbers(tmp_path):
    state = ProjectState(
        history=[
            {
                "iterations": np.int64(4),
                "energy": np.float64(0.25),
                "per_term": np.array([1.0, 2.0]),
            }
        ]
    )
    loaded = load_project(save_project(tmp_path / "h.plproj", state))
    assert loaded.history == [{"iterations": 4, "energy": 0.25, "per_term": [1.0, 2.0]}]
    assert type(loaded.history[0]["iterations"]) is int


def test_state_refuses_bad_arrays():
    with pytest.raises(ValueError, match=r"shape \(k, 3\)"):
        MeshArrays(np.zeros((4, 2)), [[0, 1, 2]])
    with pytest.raises(ValueError, match="refer to vertex 7"):
        MeshArrays(np.zeros((4, 3)), [[0, 1, 7]])
    with pytest.raises(ValueError, match="integer"):
        MeshArrays(np.zeros((4, 3)), [[0.0, 1.0, 2.0]])
    with pytest.raises(ValueError, match="non-finite"):
        MeshArrays(np.full((3, 3), np.nan), [[0, 1, 2]])
    with pytest.raises(ValueError, match="2 plane normals but 3 offsets"):
        Planes(np.zeros((2, 3)), np.zeros(3))
    with pytest.raises(ValueError, match="handle 4"):
        ProjectState(handles={4: [1.0, 2.0]})


# ------------------------------------------------------------------------------------------
# Atomic saves
# ------------------------------------------------------------------------------------------


def test_failed_save_keeps_the_old_file_and_leaves_no_temp(tmp_path, rng, monkeypatch):
    folder = tmp_path / "projects"
    folder.mkdir()
    path = folder / "roof.plproj"
    first = random_state(rng)
    save_project(path, first)
    before = path.read_bytes()

    def broken_replace(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(project_module.os, "replace", broken_replace)
    second = random_state(rng)
    with pytest.raises(ProjectError, match="No space left on device"):
        save_project(path, second)
    assert path.read_bytes() == before
    assert sorted(p.name for p in folder.iterdir()) == ["roof.plproj"]
    monkeypatch.undo()
    assert load_project(path) == first


def test_save_over_existing_file_keeps_its_permissions(tmp_path):
    path = tmp_path / "roof.plproj"
    save_project(path, ProjectState(name="a"))
    os.chmod(path, 0o640)
    save_project(path, ProjectState(name="b"))
    assert (path.stat().st_mode & 0o777) == 0o640
    assert load_project(path).name == "b"


def test_save_into_missing_folder_is_a_project_error(tmp_path):
    with pytest.raises(ProjectError, match="does not exist"):
        save_project(tmp_path / "nowhere" / "roof.plproj", ProjectState())


# ------------------------------------------------------------------------------------------
# Versions and migrations
# ------------------------------------------------------------------------------------------


def test_newer_schema_is_refused_with_a_clear_message(tmp_path):
    document, arrays = state_to_raw(ProjectState())
    document["schema_version"] = 7
    path = write_raw(tmp_path / "future.plproj", document, arrays)
    before = _fingerprint(path)
    with pytest.raises(ProjectError) as info:
        load_project(path)
    message = str(info.value)
    assert (
        f"made by a newer planarlines (schema 7); this one reads up to {SCHEMA_VERSION}" in message
    )
    assert "future.plproj" in message
    assert _fingerprint(path) == before


def test_every_past_schema_has_a_migration_and_a_golden_file():
    assert sorted(MIGRATIONS) == list(range(SCHEMA_VERSION))
    for version in range(SCHEMA_VERSION + 1):
        assert (DATA / f"project_v{version}.plproj").is_file()


def test_v0_golden_file_migrates_to_what_it_says(tmp_path):
    path = DATA / "project_v0.plproj"
    before = _fingerprint(path)
    old, old_arrays = read_raw(path)
    assert old["version"] == 0 and "schema_version" not in old

    state = load_project(path)

    assert _fingerprint(path) == before
    # Schema 0 stored theta in degrees; schema 1 in radians.
    assert state.picks == [(p["d"], math.radians(p["theta_deg"])) for p in old["planes"]]
    # Positional lambdas (Table 2's columns) became named weights.
    assert list(state.weights.values()) == old["lambdas"]
    assert list(state.weights) == ["pp", "pq", "orth", "static", "fair", "prox", "prox_tan"]
    assert state.options["plane_mode"] == ("vertical" if old["vertical_planes"] else "free")
    assert state.options["iterations"] == old["iterations"] and state.options["mode"] == "pq"
    assert state.camera == Camera(*old["camera"])
    assert state.surface.vertices.tobytes() == old_arrays["surface_vertices"].tobytes()
    assert state.mesh.faces.tobytes() == old_arrays["quad_faces"].tobytes()
    assert state.fixed.tolist() == old_arrays["fixed"].tolist()
    assert state.mesh.grid_ij is None and state.forces is None and state.handles == {}


def test_v2_golden_file_loads_to_the_trimmed_golden_state():
    from app.project.meshes import quad_mesh

    state = load_project(DATA / "project_v2.plproj")
    assert state == _golden_module().golden_state_v2()
    # the trimmed mesh comes back as the solver's mesh: quads, its pentagon, its polylines
    mesh = quad_mesh(state.mesh)
    assert mesh.n_faces == 5 and [p.tolist() for p in mesh.polygons] == [[7, 10, 12, 11, 8]]
    assert [len(f) for f in mesh.families] == [3, 4]
    assert mesh.families[1].polylines[-1].vertices.tolist() == [9, 10, 12, 11]
    assert state.mesh.trim.cuts.tolist() == [12]


def test_v1_golden_file_loads_to_the_golden_state():
    path = DATA / "project_v1.plproj"
    before = _fingerprint(path)
    assert load_project(path) == _golden_module().golden_state()
    assert _fingerprint(path) == before


def test_migrations_are_pure():
    document, arrays = _golden_module().v0_document_and_arrays()
    raw = {"project": copy.deepcopy(document), "arrays": {k: v.copy() for k, v in arrays.items()}}
    snapshot = copy.deepcopy(raw)
    first = migrate(raw)
    second = migrate(raw)
    assert raw["project"] == snapshot["project"]
    assert all(np.array_equal(raw["arrays"][k], snapshot["arrays"][k]) for k in snapshot["arrays"])
    assert first["project"] == second["project"]
    assert first["project"]["schema_version"] == SCHEMA_VERSION


def test_a_saved_file_reopens_as_the_current_schema(tmp_path, rng):
    document, _ = read_raw(save_project(tmp_path / "a.plproj", random_state(rng)))
    assert document["format"] == "planarlines-project"
    assert document["schema_version"] == SCHEMA_VERSION


# ------------------------------------------------------------------------------------------
# Damaged files: a ProjectError naming the problem, and the file left alone
# ------------------------------------------------------------------------------------------


def _rewrite(source: Path, target: Path, *, json_text=None, arrays=None, drop=()):
    """Copy a project zip, replacing project.json text or the arrays, or dropping members."""
    with zipfile.ZipFile(source) as zin, zipfile.ZipFile(target, "w") as zout:
        for name in zin.namelist():
            if name in drop:
                continue
            data = zin.read(name)
            if name == "project.json" and json_text is not None:
                data = json_text.encode("utf-8")
            if name == "arrays.npz" and arrays is not None:
                buffer = io.BytesIO()
                np.savez(buffer, **arrays)
                data = buffer.getvalue()
            zout.writestr(name, data)
    return target


@pytest.fixture
def good_file(tmp_path):
    return save_project(tmp_path / "good.plproj", _golden_module().golden_state())


def _arrays_of(path: Path) -> dict:
    return read_raw(path)[1]


def _document_of(path: Path) -> dict:
    return read_raw(path)[0]


def damaged_cases(good: Path, tmp: Path):
    arrays = _arrays_of(good)
    document = _document_of(good)
    data = good.read_bytes()
    yield "truncated", _write(tmp / "truncated.plproj", data[: len(data) // 2]), "not a zip archive"
    yield (
        "not a zip",
        _write(tmp / "text.plproj", b"hello, I am a text file\n"),
        "not a zip archive",
    )
    yield "empty", _write(tmp / "empty.plproj", b""), "not a zip archive"
    yield (
        "no json",
        _rewrite(good, tmp / "nojson.plproj", drop=("project.json",)),
        "no project.json",
    )
    yield (
        "bad json",
        _rewrite(good, tmp / "badjson.plproj", json_text='{"format": "planarlines-project", '),
        "project.json is damaged",
    )
    yield "json list", _rewrite(good, tmp / "list.plproj", json_text="[1, 2]"), "expected an object"
    yield (
        "other format",
        _rewrite(good, tmp / "fmt.plproj", json_text=json.dumps({**document, "format": "x"})),
        "not a planarlines project (format 'x'",
    )
    yield (
        "no version",
        _rewrite(
            good,
            tmp / "nover.plproj",
            json_text=json.dumps({k: v for k, v in document.items() if k != "schema_version"}),
        ),
        "schema version is missing",
    )
    yield (
        "no arrays",
        _rewrite(good, tmp / "noarrays.plproj", drop=("arrays.npz",)),
        "'surface.vertices' (surface vertices) is missing",
    )
    missing = {k: v for k, v in arrays.items() if k != "mesh.faces"}
    yield "missing array", _rewrite(good, tmp / "missing.plproj", arrays=missing), "'mesh.faces'"
    yield (
        "wrong shape",
        _rewrite(
            good,
            tmp / "shape.plproj",
            arrays={**arrays, "mesh.faces": arrays["mesh.faces"][:, :3].copy()},
        ),
        "'mesh.faces' (mesh faces) has shape (6, 3), expected (k, 4)",
    )
    yield (
        "wrong dtype",
        _rewrite(
            good,
            tmp / "dtype.plproj",
            arrays={**arrays, "surface.vertices": arrays["surface.vertices"].astype(np.float32)},
        ),
        "has dtype float32, expected float64",
    )
    yield (
        "nan vertex",
        _rewrite(
            good,
            tmp / "nan.plproj",
            arrays={**arrays, "mesh.vertices": np.full_like(arrays["mesh.vertices"], np.nan)},
        ),
        "non-finite",
    )
    bad_faces = arrays["mesh.faces"].copy()
    bad_faces[2, 1] = 99
    yield (
        "face index",
        _rewrite(good, tmp / "faces.plproj", arrays={**arrays, "mesh.faces": bad_faces}),
        "refer to vertex 99",
    )
    yield (
        "fixed index",
        _rewrite(good, tmp / "fixed.plproj", arrays={**arrays, "fixed": np.array([0, 12])}),
        "fixed vertices refer to vertex 12, but the quad mesh has 12 vertices",
    )
    yield (
        "bad option",
        _rewrite(
            good,
            tmp / "opt.plproj",
            json_text=json.dumps({**document, "options": {**document["options"], "mode": "x"}}),
        ),
        "options.mode must be one of",
    )
    yield (
        "bad faces",
        _rewrite(
            good,
            tmp / "faces_kind.plproj",
            json_text=json.dumps(
                {**document, "options": {**document["options"], "faces": "twisted"}}
            ),
        ),
        "options.faces must be one of planar, orthogonal",
    )
    yield (
        "bad pick",
        _rewrite(good, tmp / "pick.plproj", json_text=json.dumps({**document, "picks": [[1.0]]})),
        "pick 0 must be a [d, theta] pair",
    )
    yield (
        "negative weight",
        _rewrite(good, tmp / "w.plproj", json_text=json.dumps({**document, "weights": {"pp": -1}})),
        "weight 'pp' must not be negative",
    )
    # A flipped byte inside the compressed arrays: the zip's CRC check catches it.
    corrupt = bytearray(data)
    start = data.find(b"arrays.npz") + 200
    corrupt[start] ^= 0xFF
    yield "bit flip", _write(tmp / "flip.plproj", bytes(corrupt)), "damaged"


def _write(path: Path, data: bytes) -> Path:
    path.write_bytes(data)
    return path


def _assert_refused(cases) -> None:
    """Each damaged file gives a ProjectError naming it and the problem, and stays as it was."""
    for label, path, expected in cases:
        before = _fingerprint(path)
        with pytest.raises(ProjectError) as info:
            load_project(path)
        message = str(info.value)
        assert expected in message, f"{label}: {message}"
        assert path.name in message, f"{label}: {message}"
        assert _fingerprint(path) == before, label


def test_damaged_files_give_project_errors_and_stay_untouched(good_file, tmp_path):
    cases = list(damaged_cases(good_file, tmp_path))
    assert len(cases) >= 18
    _assert_refused(cases)


def test_missing_file_and_folder(tmp_path):
    with pytest.raises(ProjectError, match="no such file"):
        load_project(tmp_path / "nothing.plproj")
    with pytest.raises(ProjectError, match="is a folder"):
        load_project(tmp_path)


# ------------------------------------------------------------------------------------------
# Autosave and recovery
# ------------------------------------------------------------------------------------------


def test_autosave_of_an_untitled_project_is_offered_and_discarded(tmp_path, rng):
    state = random_state(rng)
    saver = Autosaver()
    written = saver.save(state)
    recovery_folder = Path(os.environ["PLANARLINES_CONFIG_DIR"]) / "recovery"
    assert written.parent == recovery_folder and written.suffix == ".autosave"
    offers = find_recovery()
    assert [r.path for r in offers] == [written]
    assert offers[0].original is None and offers[0].name == state.name
    assert load_project(offers[0].path) == state
    saver.discard()
    assert not written.exists() and find_recovery() == []


def test_autosave_of_a_saved_project_is_offered_until_the_project_is_saved(tmp_path, rng):
    path = save_project(tmp_path / "roof.plproj", random_state(rng))
    saver = Autosaver(path)
    newer = random_state(rng)
    written = saver.save(newer)
    # The project file is older than the autosave (a crash before the next save).
    os.utime(path, (path.stat().st_atime, path.stat().st_mtime - 60))
    offers = find_recovery(path)
    assert [r.path for r in offers] == [written] and offers[0].original == path
    assert load_project(written) == newer
    assert find_recovery(tmp_path / "other.plproj") == []
    # Saved after the autosave was written: nothing to recover.
    save_project(path, newer)
    os.utime(path, (path.stat().st_atime, path.stat().st_mtime + 60))
    assert find_recovery(path) == []


def test_autosaver_follows_save_as_and_skips_damaged_autosaves(tmp_path, rng):
    saver = Autosaver()
    untitled = saver.save(ProjectState(name="draft"))
    saver.set_project_path(tmp_path / "named.plproj")
    assert not untitled.exists()  # the untitled copy belongs to the new name now
    named = saver.save(ProjectState(name="draft"))
    assert "named-" in named.name
    (named.parent / "junk.autosave").write_bytes(b"not a zip")
    assert [r.path for r in find_recovery()] == [named]


def test_two_untitled_sessions_do_not_overwrite_each_other():
    a, b = Autosaver(), Autosaver()
    assert a.path != b.path
    a.save(ProjectState(name="a"))
    b.save(ProjectState(name="b"))
    assert sorted(r.name for r in find_recovery()) == ["a", "b"]


# ------------------------------------------------------------------------------------------
# The panel modes' states (funicular, PP+90°) inside a project
# ------------------------------------------------------------------------------------------


def _with_modes(rng) -> ProjectState:
    from tests.app.gui.mode_samples import funicular_state, pp90_state

    state = random_state(rng)
    state.modes = {"funicular": funicular_state(rng), "pp90": pp90_state(rng)}
    state.__post_init__()  # coerce, as construction does
    return state


def test_mode_states_round_trip_exactly(tmp_path, rng):
    state = _with_modes(rng)
    loaded = load_project(save_project(tmp_path / "modes.plproj", state))
    assert loaded == state
    pp = loaded.modes["pp90"]
    assert pp["mesh"]["vertices"].dtype == np.float64 and pp["fixed"].dtype == np.int64
    assert pp["mesh"]["vertices"].tobytes() == state.modes["pp90"]["mesh"]["vertices"].tobytes()
    assert math.copysign(1.0, pp["mesh"]["vertices"][0, 0]) == -1.0
    assert pp["a1"] == 0.1 + 0.2 and pp["horizontal_family"] == "V"
    assert math.isnan(pp["history"][0]["orth"])
    fun = loaded.modes["funicular"]
    assert (
        fun["outcome"]["forces"].tobytes()
        == state.modes["funicular"]["outcome"]["forces"].tobytes()
    )
    assert fun["outcome"]["report"]["pq"] is False
    # the arrays live in arrays.npz, named by their path; the JSON holds references
    document, arrays = read_raw(tmp_path / "modes.plproj")
    assert document["modes"]["pp90"]["fixed"] == {"$array": "modes.pp90.fixed"}
    assert "modes.funicular.outcome.vertices" in arrays
    # and the same state gives the same bytes
    again = save_project(tmp_path / "again.plproj", state.copy())
    assert again.read_bytes() == (tmp_path / "modes.plproj").read_bytes()


def test_equality_sees_a_change_in_a_mode_state(rng):
    state = _with_modes(rng)
    other = state.copy()
    assert other == state
    other.modes["funicular"]["outcome"]["forces"][2] = np.nextafter(
        other.modes["funicular"]["outcome"]["forces"][2], np.inf
    )
    assert other != state
    other = state.copy()
    other.modes["pp90"]["fixed"] = other.modes["pp90"]["fixed"].astype(np.float64)
    assert other != state  # same numbers, another dtype
    other = state.copy()
    del other.modes["pp90"]
    assert other != state


def test_a_mode_state_must_be_plain_data():
    with pytest.raises(ValueError, match="modes.pp90.x: arrays must hold floats or integers"):
        ProjectState(modes={"pp90": {"x": np.array(["a"])}})
    with pytest.raises(ValueError, match=r"modes.pp90.x\[0\]: arrays inside lists"):
        ProjectState(modes={"pp90": {"x": [np.zeros(2)]}})
    with pytest.raises(ValueError, match="unknown mode 'pq'"):
        ProjectState(modes={"pq": {}})
    with pytest.raises(ValueError, match="cannot be stored"):
        ProjectState(modes={"funicular": {"x": object()}})


def test_files_without_modes_still_load(tmp_path):
    """Files written before the panels were saved (the golden file of schema 1, too)."""
    golden = load_project(DATA / "project_v1.plproj")
    assert golden.modes == {}
    assert "modes" not in read_raw(DATA / "project_v1.plproj")[0]
    good = save_project(tmp_path / "g.plproj", golden)
    document = {k: v for k, v in _document_of(good).items() if k != "modes"}
    old = _rewrite(good, tmp_path / "old.plproj", json_text=json.dumps(document))
    assert load_project(old) == golden


def damaged_mode_cases(good: Path, tmp: Path):
    document = _document_of(good)
    arrays = _arrays_of(good)
    modes = document["modes"]

    def with_modes(name, new_modes, new_arrays=None):
        return _rewrite(
            good,
            tmp / f"{name}.plproj",
            json_text=json.dumps({**document, "modes": new_modes}),
            arrays=new_arrays,
        )

    def edit(mode, **entries):
        return {**modes, mode: {**modes[mode], **entries}}

    yield "not an object", with_modes("list", [1, 2]), "'modes' must be an object"
    yield "unknown mode", with_modes("unknown", {**modes, "dome": {}}), "unknown mode 'dome'"
    yield "state not an object", with_modes("str", {"pp90": "x"}), "modes.pp90 must be an object"
    missing = {k: v for k, v in modes["pp90"].items() if k != "fixed"}
    yield "missing entry", with_modes("missing", {"pp90": missing}), "modes.pp90.fixed is missing"
    yield (
        "out of range",
        with_modes("range", edit("pp90", a0=7.5)),
        "modes.pp90.a0 must be in [-1.0, 2.0], got 7.5",
    )
    yield (
        "not a flag",
        with_modes("flag", edit("funicular", pq="yes")),
        "modes.funicular.pq must be true or false",
    )
    yield (
        "bad choice",
        with_modes("choice", edit("funicular", design_kind="dome")),
        "modes.funicular.design_kind must be one of",
    )
    yield (
        "a designer's weight below zero",
        with_modes("user", edit("funicular", user_weights={"fair": -1.0})),
        "modes.funicular.user_weights.fair must be ≥ 0",
    )
    yield (
        "bad reference",
        with_modes("ref", edit("pp90", fixed={"$array": 3})),
        'modes.pp90.fixed must be {"$array": name}',
    )
    yield (
        "missing array",
        with_modes("noarray", edit("pp90", fixed={"$array": "modes.pp90.nothing"})),
        "the array 'modes.pp90.nothing' (modes.pp90.fixed) is missing",
    )
    yield (
        "wrong dtype",
        with_modes(
            "dtype",
            modes,
            {**arrays, "modes.pp90.fixed": arrays["modes.pp90.fixed"].astype(np.int32)},
        ),
        "(modes.pp90.fixed) has dtype int32, expected float64 or int64",
    )
    yield (
        "float indices",
        with_modes(
            "fidx",
            modes,
            {**arrays, "modes.pp90.fixed": arrays["modes.pp90.fixed"].astype(np.float64)},
        ),
        "modes.pp90.fixed must be an array of int64, got float64",
    )
    bad_supports = arrays["modes.funicular.supports"].copy()
    bad_supports[-1] = 12
    yield (
        "support index",
        with_modes("support", modes, {**arrays, "modes.funicular.supports": bad_supports}),
        "modes.funicular.supports refer to vertex 12, but the design has 12 vertices",
    )
    yield (
        "wrong shape",
        with_modes(
            "shape",
            modes,
            {**arrays, "modes.pp90.handle_targets": np.zeros((1, 2))},
        ),
        "modes.pp90.handle_targets has shape (1, 2), expected (k, 3)",
    )
    nan = arrays["modes.funicular.outcome.forces"].copy()
    nan[0] = np.nan
    yield (
        "nan force",
        with_modes("nan", modes, {**arrays, "modes.funicular.outcome.forces": nan}),
        "modes.funicular.outcome.forces holds non-finite numbers",
    )
    yield (
        "forces per edge",
        with_modes("edges", modes, {**arrays, "modes.funicular.outcome.forces": np.zeros(4)}),
        "modes.funicular.outcome.forces has 4 rows, expected 5",
    )


def test_damaged_mode_states_give_project_errors(tmp_path, rng):
    good = save_project(tmp_path / "good.plproj", _with_modes(rng))
    cases = list(damaged_mode_cases(good, tmp_path))
    assert cases
    _assert_refused(cases)
