"""``planarlines shading``: files, the Fig. 22 effect on a real result, one-line refusals."""

import json

import numpy as np
import pytest

from app.cli import COMMANDS, Command
from app.cli import main as cli_main
from app.cli.shading import add_shading, cmd_shading
from resources import example_path

# the command table with ``shading`` in it, whether or not app.cli registers it yet
_COMMANDS = {**COMMANDS, "shading": Command(add_shading, cmd_shading)}


def main(argv):
    return cli_main(argv, commands=_COMMANDS)


@pytest.fixture(scope="module")
def result_dir(tmp_path_factory):
    """A P+PQ result of the saddle: six vertical planes of family U."""
    out = tmp_path_factory.mktemp("saddle") / "result"
    code = main(["rationalize", str(example_path("saddle")), "--auto", "6", "--out", str(out)])
    assert code == 0
    return out


def _u_plane_normal(result_dir):
    families = json.loads((result_dir / "polylines.json").read_text())["families"]
    u = next(f for f in families if f["name"] == "U")
    normals = np.array([pl["plane"]["normal"] for pl in u["polylines"] if "plane" in pl])
    n = normals.mean(axis=0)
    assert abs(n[2]) < 1e-9  # vertical planes
    return n / np.linalg.norm(n)


def test_a_sun_in_the_planes_lets_more_light_through(result_dir, tmp_path):
    n = _u_plane_normal(result_dir)
    along = np.cross(n, [0.0, 0.0, 1.0])  # horizontal, inside the planes
    e = np.radians(40.0)
    parallel = np.cos(e) * along + np.sin(e) * np.array([0, 0, 1.0])
    across = np.cos(e) * n + np.sin(e) * np.array([0, 0, 1.0])
    out = tmp_path / "shading"
    argv = ["shading", str(result_dir), "--out", str(out)]
    for s in (parallel, across, [0.0, 0.0, 1.0]):
        argv += ["--sun", *(f"{c:.6f}" for c in s)]  # argparse takes -1e-05 for an option
    assert main(argv) == 0
    assert (out / "shading.png").stat().st_size > 0
    doc = json.loads((out / "shading.json").read_text())
    assert doc["times"] is None and doc["panels"] == "clear" and doc["resolution"] == 400
    assert doc["n_beams"] == 6  # the planar polylines only
    assert np.allclose(np.linalg.norm(doc["sun"], axis=1), 1.0)
    lit = doc["light_fraction"]
    assert len(lit) == 3 and all(0.0 < f <= 1.0 for f in lit)
    assert lit[0] > lit[1] + 0.02
    assert doc["beam_height"] > 0 and doc["footprint_area"] > 0
    assert doc["elevation_deg"][:2] == pytest.approx([40.0, 40.0])


def test_a_day_with_opaque_panels(result_dir, tmp_path):
    out = tmp_path / "day"
    argv = ["shading", str(result_dir), "--latitude", "48", "--day", "172"]
    argv += ["--hours", "9", "15", "3", "--panels", "opaque", "--resolution", "120"]
    assert main([*argv, "--beam-height", "0.5", "--out", str(out)]) == 0
    doc = json.loads((out / "shading.json").read_text())
    assert doc["times"] == [9.0, 12.0, 15.0] and doc["beam_height"] == 0.5
    assert doc["azimuth_deg"][1] == pytest.approx(180.0)
    # the panels shade nearly all the ground: only a band along the edges stays lit
    assert all(0.0 <= f < 0.5 for f in doc["light_fraction"])


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--sun", "1", "0", "-0.2"], "below the horizon"),
        (["--sun", "0", "0", "0"], "not all zero"),
        (
            ["--latitude", "48", "--day", "172", "--hours", "2", "12", "3"],
            "below the horizon at 2 h",
        ),
        (["--latitude", "48", "--hours", "8", "12", "3"], "--day"),
        (["--latitude", "48", "--day", "400", "--hours", "8", "12", "3"], "1..366"),
        (["--latitude", "48", "--day", "80", "--hours", "8", "12", "x"], "whole number"),
        (["--sun", "0", "0", "1", "--day", "80"], "--latitude"),
        (["--sun", "0", "0", "1", "--resolution", "0"], "resolution"),
        (["--sun", "0", "0", "1", "--beam-height", "-1"], "beam-height"),
    ],
)
def test_bad_input_is_one_line(result_dir, tmp_path, capsys, extra, message):
    code = main(["shading", str(result_dir), *extra, "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2
    assert message in err and err.count("\n") == 1


def test_a_missing_result_folder_is_one_line(tmp_path, capsys):
    code = main(
        ["shading", str(tmp_path / "nowhere"), "--sun", "0", "0", "1", "--out", str(tmp_path / "o")]
    )
    err = capsys.readouterr().err
    assert code == 2 and "no such result folder" in err and err.count("\n") == 1
