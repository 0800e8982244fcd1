"""The commands' ``--out`` folders: written in a temporary folder beside ``--out`` and moved
into place on success, marked, refused where they would overwrite something else, and
untouched by a failed run."""

import errno
import fcntl
import json
import os
import shutil
import stat

import numpy as np
import pytest

from app.io.atomic import current_umask
from app.io.figures import save_heatmap_png
from app.io.results import MARKER
from app.io.surfaces import save_surface
from app.main import main
from solver.core.surface import TriangleSurface

ARCH = [[-10.0, 0.0, 0.0], [-5.0, 4.0, 0.0], [0.0, 5.0, 0.0], [5.0, 3.5, 0.0], [10.0, 0.0, 0.0]]
WUNDERLICH = ["--origin", "0", "-6", "--a0", "-0.3", "--a1", "1", "--samples", "8", "15"]
PP90_FILES = {"mesh.obj", "polylines.json", "splines.json", "report.json", MARKER}
FORMFIND = ["formfind", "--size", "12", "8", "--grid", "10", "8", "--rise", "3"]
OUT_COMMANDS = (
    "example",
    "rationalize",
    "formfind",
    "funicular",
    "wunderlich",
    "propagate",
    "optimize",
    "fabricate",
    "shading",
)


@pytest.fixture
def inputs(tmp_path):
    folder = tmp_path / "inputs"
    folder.mkdir()
    return folder


@pytest.fixture
def curve(inputs):
    path = inputs / "curve.json"
    path.write_text(json.dumps({"points": ARCH}))
    return str(path)


@pytest.fixture(scope="module")
def earlier(tmp_path_factory):
    """A result made once; the tests that need an earlier result copy it."""
    folder = tmp_path_factory.mktemp("earlier")
    curve = folder / "curve.json"
    curve.write_text(json.dumps({"points": ARCH}))
    assert _wunderlich(str(curve), folder / "result") == 0
    return folder / "result"


def _copy(earlier, out):
    shutil.copytree(earlier, out, symlinks=True)


@pytest.fixture
def umask_022():
    old = os.umask(0o022)
    yield
    os.umask(old)


def _wunderlich(curve, out, *extra):
    return main(["wunderlich", "--curve", curve, *WUNDERLICH, "--out", str(out), *extra])


def _snapshot(folder):
    """Every entry below ``folder``: name -> (kind, bytes or link target, mode)."""
    out = {}
    for root, dirs, files in os.walk(folder):
        for name in dirs + files:
            path = os.path.join(root, name)
            st = os.lstat(path)
            if stat.S_ISLNK(st.st_mode):
                what = ("link", os.readlink(path))
            elif stat.S_ISDIR(st.st_mode):
                what = ("dir", None)
            else:
                with open(path, "rb") as fh:
                    what = ("file", fh.read())
            out[os.path.relpath(path, folder)] = (*what, stat.S_IMODE(st.st_mode))
    return out


def _leftovers(parent):
    """Temporary folders of result_folder left in ``parent``."""
    return sorted(n for n in os.listdir(parent) if ".planarlines-" in n)


def _one_line(capsys):
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


# ---------------------------------------------------------------------------------- success
def test_a_result_is_written_beside_out_and_moved_into_place(curve, tmp_path, monkeypatch):
    out = tmp_path / "o"
    targets = []
    real_replace = os.replace

    def spy(src, dst, *args, **kwargs):
        targets.append(os.path.dirname(os.fspath(dst)))
        return real_replace(src, dst, *args, **kwargs)

    monkeypatch.setattr(os, "replace", spy)
    assert _wunderlich(curve, out) == 0
    assert targets and all(
        os.path.basename(t).startswith(".o.planarlines-tmp-")
        and os.path.dirname(t) == str(tmp_path)
        for t in targets
    )
    assert set(os.listdir(out)) == PP90_FILES
    marker = json.loads((out / MARKER).read_text())
    assert marker["format"] == "planarlines-result" and marker["command"] == "wunderlich"
    assert marker["status"] == "ok" and marker["version"] and marker["time"]
    assert set(marker["files"]) == PP90_FILES - {MARKER}
    assert _leftovers(tmp_path) == []


def test_a_new_run_replaces_an_earlier_result_entirely(earlier, curve, tmp_path):
    out = tmp_path / "o"
    _copy(earlier, out)
    (out / "mesh.obj").write_text("an old mesh\n")
    assert _wunderlich(curve, out) == 0
    assert (out / "mesh.obj").read_text().startswith("# planarlines")
    assert set(os.listdir(out)) == PP90_FILES and _leftovers(tmp_path) == []


def test_an_earlier_versions_result_without_a_marker_is_replaced(curve, tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    for name in ("mesh.obj", "report.json", "heatmap.png"):
        (out / name).write_text("stale")
    assert _wunderlich(curve, out) == 0
    assert set(os.listdir(out)) == PP90_FILES  # no heatmap.png of another run is left


def test_an_empty_folder_is_used_and_keeps_its_mode(curve, tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    out.chmod(0o750)
    assert _wunderlich(curve, out) == 0
    assert set(os.listdir(out)) == PP90_FILES
    assert stat.S_IMODE(out.stat().st_mode) == 0o750


def test_every_command_with_out_takes_force(capsys):
    for command in OUT_COMMANDS:
        with pytest.raises(SystemExit) as exc:
            main([command, "--help"])
        assert exc.value.code == 0
        assert "--force" in capsys.readouterr().out, command


# ---------------------------------------------------------------------------------- refusals
def test_a_foreign_folder_is_refused_without_force(curve, tmp_path, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("my notes")
    (out / "mesh.obj").write_text("my mesh")
    before = _snapshot(out)
    assert _wunderlich(curve, out) == 2
    assert _one_line(capsys) == (
        f"planarlines: error: --out {out}: not empty and not a planarlines result folder; "
        "choose an empty or new folder, or add --force"
    )
    assert _snapshot(out) == before and _leftovers(tmp_path) == []


def test_a_folder_with_a_broken_or_incomplete_marker_is_foreign(earlier, curve, tmp_path, capsys):
    out = tmp_path / "o"
    _copy(earlier, out)
    (out / "extra.txt").write_text("not listed in the marker")
    assert _wunderlich(curve, out) == 2
    assert "not a planarlines result folder" in _one_line(capsys)
    (out / "extra.txt").unlink()
    (out / MARKER).write_text("{not json")
    assert _wunderlich(curve, out) == 2
    assert "not a planarlines result folder" in _one_line(capsys)


@pytest.mark.parametrize(
    ("given", "needle"),
    [
        ("", "--out: the name is empty"),
        ("/", "--out /: is the root folder"),
        (".", "--out .: is or holds the current folder"),
        ("..", "--out ..: is or holds the current folder"),
        ("{home}", "is or holds the home folder"),
        ("{home}/..", "is or holds the home folder"),
    ],
)
def test_root_home_and_current_folders_are_never_used(
    curve, tmp_path, monkeypatch, capsys, given, needle
):
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    home = tmp_path / "users" / "me"
    home.mkdir(parents=True)
    monkeypatch.setenv("HOME", str(home))
    given = given.format(home=home)
    before = _snapshot(tmp_path)
    assert _wunderlich(curve, given, "--force") == 2
    assert needle in _one_line(capsys)
    assert _snapshot(tmp_path) == before


def test_a_symlink_at_out_is_refused_and_its_target_untouched(earlier, curve, tmp_path, capsys):
    target = tmp_path / "elsewhere"
    _copy(earlier, target)
    before = _snapshot(target)
    link = tmp_path / "link"
    link.symlink_to(target)
    for extra in ((), ("--force",)):
        assert _wunderlich(curve, link, *extra) == 2
        assert f"--out {link}: is a symbolic link (to {target})" in _one_line(capsys)
    assert link.is_symlink() and _snapshot(target) == before


def test_a_file_at_out_is_refused(curve, tmp_path, capsys):
    path = tmp_path / "o"
    path.write_text("a file")
    assert _wunderlich(curve, path, "--force") == 2
    assert f"--out {path}: exists and is not a folder" in _one_line(capsys)
    assert path.read_text() == "a file"


def test_a_folder_holding_an_input_is_refused(earlier, tmp_path, capsys):
    out = tmp_path / "o"
    curve = tmp_path / "c.json"
    curve.write_text(json.dumps({"points": ARCH}))
    _copy(earlier, out)
    before = _snapshot(out)
    # fabricate a result into its own folder would replace the mesh it reads
    assert main(["fabricate", str(out), "--beam-height", "0.1", "--out", str(out)]) == 2
    assert f"--out {out}: holds the input {out}" in _one_line(capsys)
    (out / "c.json").write_text(curve.read_text())
    assert _wunderlich(str(out / "c.json"), out, "--force") == 2
    assert "holds the input" in _one_line(capsys)
    (out / "c.json").unlink()
    assert _snapshot(out) == before


# ---------------------------------------------------------------------------------- --force
def test_force_moves_the_files_in_and_leaves_the_rest(curve, tmp_path, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("my notes")
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    (out / "mesh.obj").symlink_to(victim)  # a link in the way is replaced, not followed
    assert _wunderlich(curve, out, "--force") == 0
    assert victim.read_text() == "precious"
    assert not (out / "mesh.obj").is_symlink() and (out / "mesh.obj").stat().st_size > 100
    assert (out / "notes.txt").read_text() == "my notes"
    assert set(os.listdir(out)) == PP90_FILES | {"notes.txt"}
    assert set(json.loads((out / MARKER).read_text())["files"]) == PP90_FILES - {MARKER}
    # still not a result folder of its own: the next run needs --force again
    assert _wunderlich(curve, out) == 2
    assert "add --force" in _one_line(capsys)
    # an earlier result's file that this run does not write goes; the user's stay
    marker = json.loads((out / MARKER).read_text())
    marker["files"].append("heatmap.png")
    (out / MARKER).write_text(json.dumps(marker))
    (out / "heatmap.png").write_text("an old heatmap")
    assert _wunderlich(curve, out, "--force") == 0
    assert set(os.listdir(out)) == PP90_FILES | {"notes.txt"} and _leftovers(tmp_path) == []


def test_heatmap_files_never_go_through_a_link(tmp_path):
    """rationalize writes heatmap.png and heatmap.npz atomically: links already there (with
    --force into a folder that holds them) are replaced and their targets untouched."""
    n = 10
    u = np.linspace(-5, 5, n)
    x, y = np.meshgrid(u, u, indexing="ij")
    v = np.column_stack([x.ravel(), y.ravel(), 0.02 * (x**2 + y**2).ravel()])
    a = (np.arange(n - 1)[:, None] * n + np.arange(n - 1)).ravel()
    tri = np.concatenate([np.stack([a, a + n, a + n + 1], 1), np.stack([a, a + n + 1, a + 1], 1)])
    surface = tmp_path / "dome.obj"
    save_surface(surface, TriangleSurface(v, tri, name="dome"))
    out = tmp_path / "o"
    out.mkdir()
    victims = {}
    for name in ("heatmap.png", "heatmap.npz"):
        victims[name] = tmp_path / f"victim-{name}"
        victims[name].write_text("precious")
        (out / name).symlink_to(victims[name])
    argv = ["rationalize", str(surface), "--auto", "4", "--iterations", "3", "--out", str(out)]
    assert main([*argv, "--force"]) == 0
    for name, victim in victims.items():
        assert victim.read_text() == "precious"
        assert not (out / name).is_symlink() and (out / name).stat().st_size > 1000
    assert np.load(out / "heatmap.npz")["values"].ndim == 2


def test_the_heatmap_writer_replaces_a_link_itself(inputs):
    """The writer on its own, not only in a fresh folder."""
    victim = inputs / "victim.png"
    victim.write_text("precious")
    link = inputs / "heatmap.png"
    link.symlink_to(victim)
    d, theta = np.linspace(-1, 1, 4), np.linspace(0, np.pi, 3, endpoint=False)
    save_heatmap_png(link, d, theta, np.full((3, 4), 0.5))
    assert victim.read_text() == "precious"
    assert not link.is_symlink() and link.read_bytes().startswith(b"\x89PNG")
    assert stat.S_IMODE(link.stat().st_mode) == 0o666 & ~current_umask()
    assert sorted(os.listdir(inputs)) == ["heatmap.png", "victim.png"]


# ---------------------------------------------------------------------------------- failures
def test_a_failed_run_leaves_the_previous_result_as_it_was(
    earlier, curve, inputs, tmp_path, capsys
):
    out = tmp_path / "o"
    _copy(earlier, out)
    before = _snapshot(out)
    bad = inputs / "edits.json"
    bad.write_text("{not json")
    assert _wunderlich(curve, out, "--edit", str(bad)) == 2
    assert "edits.json" in _one_line(capsys)
    assert _snapshot(out) == before and _leftovers(tmp_path) == []
    new = tmp_path / "new"
    assert _wunderlich(curve, new, "--edit", str(bad)) == 2
    assert not new.exists() and _leftovers(tmp_path) == []


def test_a_diagnosed_failure_replaces_the_result_by_its_report(
    earlier, curve, inputs, tmp_path, capsys
):
    """A propagation that breaks down: the report says where, no mesh of the earlier run
    stays beside it."""
    u = inputs / "U.json"
    u.write_text(
        json.dumps(
            {"normals": [[0, 0, 1], [0, 0, 1], [0, 0, 1], [-0.5, 0, 1]], "offsets": [0, 1, 2, 3]}
        )
    )
    v = inputs / "V.json"
    v.write_text(json.dumps({"parallel": {"normal": [1, 0, 0], "offsets": list(range(6))}}))
    b = inputs / "B.json"
    b.write_text(json.dumps({"points": [[x, 0, 0] for x in range(6)]}))
    out = tmp_path / "o"
    _copy(earlier, out)
    argv = ["propagate", "--u-planes", str(u), "--v-planes", str(v), "--boundary", str(b)]
    assert main([*argv, "--out", str(out)]) == 2
    assert "the propagation broke down in row 3" in _one_line(capsys)
    assert set(os.listdir(out)) == {"report.json", MARKER}
    assert json.loads((out / "report.json").read_text())["status"] == "failed"
    marker = json.loads((out / MARKER).read_text())
    assert marker["status"] == "failed" and marker["command"] == "propagate"
    assert marker["files"] == ["report.json"] and _leftovers(tmp_path) == []


_FULL = (errno.ENOSPC, "No space left on device")
_READ_ONLY = (errno.EROFS, "Read-only file system")
_DENIED = (errno.EACCES, "Permission denied")


@pytest.mark.parametrize(
    ("where", "code", "reason"),
    [
        *[
            (where, *error)
            for where in ("start", "write", "swap")
            for error in (_FULL, _READ_ONLY, _DENIED)
        ],
        *[("sync", *error) for error in (_FULL, _READ_ONLY)],
    ],
)
def test_file_system_errors_are_bad_input_and_leave_nothing_half_written(
    earlier, curve, tmp_path, monkeypatch, capsys, where, code, reason
):
    """Tests run as root, where a read-only folder made by chmod is still written: the file
    system's refusals are simulated where they happen (making the temporary folder, moving a
    written file into it, syncing one, which names no file, moving the folder into place)."""
    out = tmp_path / "o"
    _copy(earlier, out)
    before = _snapshot(out)
    error = OSError(code, os.strerror(code))
    if where == "start":
        real = os.mkdir

        def failing(path, *args, **kwargs):
            if ".o.planarlines-tmp-" in os.fspath(path):
                raise error
            return real(path, *args, **kwargs)

        monkeypatch.setattr(os, "mkdir", failing)
    elif where == "write":
        real = os.replace

        def failing(src, dst, *args, **kwargs):
            if os.path.basename(os.fspath(dst)) == "report.json":  # after mesh.obj and others
                raise OSError(code, os.strerror(code), os.fspath(src), None, os.fspath(dst))
            return real(src, dst, *args, **kwargs)

        monkeypatch.setattr(os, "replace", failing)
    elif where == "sync":
        calls = []
        real = os.fsync

        def failing(fd):
            calls.append(fd)
            if len(calls) > 3:  # after some files are written
                raise OSError(code, os.strerror(code))
            return real(fd)

        monkeypatch.setattr(os, "fsync", failing)
    else:
        real = os.rename

        def failing(src, dst, *args, **kwargs):
            if os.fspath(dst) == str(out) and ".planarlines-tmp-" in os.fspath(src):
                raise OSError(code, os.strerror(code), os.fspath(src), None, os.fspath(dst))
            return real(src, dst, *args, **kwargs)

        monkeypatch.setattr(os, "rename", failing)
    assert _wunderlich(curve, out) == 2
    line = _one_line(capsys)
    assert line == f"planarlines: error: --out {out}: cannot write the results: {reason}"
    assert _snapshot(out) == before and _leftovers(tmp_path) == []
    if where == "swap":  # the previous folder, renamed aside and back, takes the next run
        monkeypatch.undo()
        assert _wunderlich(curve, out) == 0


def test_a_name_too_long_is_bad_input(curve, tmp_path, capsys):
    before = set(os.listdir(tmp_path))
    out = tmp_path / ("a" * 300)
    assert _wunderlich(curve, out) == 2
    line = _one_line(capsys)
    assert line.startswith(f"planarlines: error: --out {out}: ") and "File name too long" in line
    assert set(os.listdir(tmp_path)) == before


# ---------------------------------------------------------------------------------- leftovers
def test_what_killed_runs_left_is_removed_and_nothing_else(earlier, curve, tmp_path):
    out = tmp_path / "o"
    _copy(earlier, out)
    killed = [
        tmp_path / ".o.planarlines-tmp-abcd1234",  # a run killed while it wrote
        tmp_path / ".o.planarlines-old-efgh5678",  # one killed after its swap
    ]
    for folder in killed:
        folder.mkdir()
        (folder / "mesh.obj").write_text("half")
    (out / ".mesh.obj.k2j4h6g8.tmp.obj").write_text("half")  # a write killed in the folder
    kept = [
        tmp_path / ".other.planarlines-tmp-abcd1234",  # another folder's
        tmp_path / ".o.planarlines-tmp-short",  # not our pattern
        tmp_path / ".o.planarlines-tmp-live1234",  # a run still going: locked
    ]
    for folder in kept:
        folder.mkdir()
    fd = os.open(kept[-1], os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        assert _wunderlich(curve, out) == 0
    finally:
        os.close(fd)
    assert not any(folder.exists() for folder in killed)
    assert all(folder.is_dir() for folder in kept)
    assert set(os.listdir(out)) == PP90_FILES


def test_a_previous_result_caught_aside_by_a_kill_is_put_back(
    earlier, curve, inputs, tmp_path, capsys
):
    """A run killed between the two renames of its swap leaves no --out folder, only the
    previous result renamed aside: the next run puts it back first."""
    out = tmp_path / "o"
    _copy(earlier, out)
    before = _snapshot(out)
    out.rename(tmp_path / ".o.planarlines-old-abcd1234")
    bad = inputs / "edits.json"
    bad.write_text("[]")
    assert _wunderlich(curve, out, "--edit", str(bad)) == 2  # fails: the old result stays
    capsys.readouterr()
    assert _snapshot(out) == before and _leftovers(tmp_path) == []
    out.rename(tmp_path / ".o.planarlines-old-abcd1234")
    assert _wunderlich(curve, out) == 0  # put back, then replaced
    assert set(os.listdir(out)) == PP90_FILES and _leftovers(tmp_path) == []


# ---------------------------------------------------------------------------------- modes
@pytest.mark.parametrize(("umask", "file_mode"), [(0o022, 0o644), (0o027, 0o640)])
def test_every_file_gets_the_mode_of_the_umask(tmp_path, umask, file_mode):
    """surface.obj included, also where the earlier result's copy was private (0600)."""
    out = tmp_path / "vault"
    old = os.umask(umask)
    try:
        assert main([*FORMFIND, "--out", str(out)]) == 0
        (out / "surface.obj").chmod(0o600)
        assert main([*FORMFIND, "--out", str(out)]) == 0
        fresh = tmp_path / "fresh"
        assert main([*FORMFIND, "--out", str(fresh)]) == 0
    finally:
        os.umask(old)
    assert set(os.listdir(out)) == {"surface.obj", "forces.json", "report.json", MARKER}
    for name in os.listdir(out):
        assert stat.S_IMODE((out / name).stat().st_mode) == file_mode, name
    assert stat.S_IMODE(fresh.stat().st_mode) == 0o777 & ~umask


def test_funicular_outputs_have_ordinary_modes(tmp_path, umask_022):
    vault = tmp_path / "vault"
    assert main([*FORMFIND, "--out", str(vault)]) == 0
    out = tmp_path / "pf"
    argv = ["funicular", str(vault / "surface.obj"), "--forces", str(vault / "forces.json")]
    assert main([*argv, "--load", "1", "--auto", "6", "--iterations", "5", "--out", str(out)]) == 0
    assert {"design_airy.obj", "airy.obj", "mesh.obj", MARKER} <= set(os.listdir(out))
    for name in os.listdir(out):
        assert stat.S_IMODE((out / name).stat().st_mode) == 0o644, name
