"""A seeded corpus of 300+ hostile inputs (tests/app/fuzz_corpus.py), run in a fresh interpreter:
every command line exits 2 with one line on stderr, every damaged surface or project file loads
or is refused with the project's own error, nothing crashes natively, every case ends within
30 s and the process stays under 2 GiB."""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys

import pytest

CORPUS = pathlib.Path(__file__).with_name("fuzz_corpus.py")

pytestmark = pytest.mark.slow


def test_hostile_corpus(tmp_path):
    proc = subprocess.run(
        [sys.executable, str(CORPUS), str(tmp_path / "corpus"), "20261217"],
        capture_output=True,
        text=True,
        timeout=900,
        check=False,
    )
    rows = [json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{")]
    started = [r["start"] for r in rows if "start" in r]
    assert proc.returncode == 0, (
        f"the corpus died (exit {proc.returncode}) in case {started[-1] if started else '?'}: "
        f"{proc.stderr[-2000:]}"
    )
    results = [r for r in rows if "kind" in r]
    assert len(results) >= 300 and len(results) == len(started)
    bad = []
    for r in results:
        if r["kind"] == "cli" and not (r["code"] == 2 and r["lines"] == 1):
            bad.append(f"{r['name']}: exit {r['code']}, {r['lines']} lines: {r['stderr']!r}")
        elif r["kind"] == "surface" and not (
            r["outcome"] == "loaded" or (r["outcome"] == "refused" and r["names_file"])
        ):
            bad.append(f"{r['name']}: {r['outcome']}")
        elif r["kind"] == "project" and r["outcome"] not in ("loaded", "refused"):
            bad.append(f"{r['name']}: {r['outcome']}")
        if r["seconds"] > 30:
            bad.append(f"{r['name']}: took {r['seconds']:.0f} s")
    assert not bad, "\n".join(bad)
    memory = rows[-1]
    assert memory["maxrss_kib"] < 2 * 1024 * 1024
    assert memory["children_maxrss_kib"] < 2 * 1024 * 1024
