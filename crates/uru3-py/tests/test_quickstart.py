"""examples/python/quickstart.py writes under the repository's git-ignored out/ by default, never
over a tracked file, and where --out says otherwise (as .ci/run's call)."""

import os
import shutil
import subprocess
import sys

import pytest

from conftest import EXAMPLES, ROOT

pytest.importorskip("matplotlib")


def tree(path):
    """The files under `path`, relative to it."""
    return sorted(
        os.path.relpath(os.path.join(d, f), path) for d, _, fs in os.walk(path) for f in fs
    )


def copy_of_the_example(tmp_path):
    """The quickstart and the design it reads, laid out as in the repository under tmp_path."""
    (tmp_path / "examples" / "python").mkdir(parents=True)
    shutil.copy(os.path.join(EXAMPLES, "python", "quickstart.py"), tmp_path / "examples" / "python")
    shutil.copy(os.path.join(EXAMPLES, "optimum.toml"), tmp_path / "examples")
    return tmp_path / "examples" / "python" / "quickstart.py"


def run(script, *args, cwd):
    return subprocess.run(
        [sys.executable, str(script), "--budget", "10", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=600,
    )


def test_the_default_output_is_out_quickstart_png_created_if_needed(tmp_path):
    script = copy_of_the_example(tmp_path)
    before = tree(tmp_path / "examples")
    elsewhere = tmp_path / "cwd"
    elsewhere.mkdir()
    r = run(script, cwd=elsewhere)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "out" / "quickstart.png").stat().st_size > 10_000
    # Nothing new beside the example (its tracked neighbours) nor in the working directory.
    assert tree(tmp_path / "examples") == before
    assert tree(elsewhere) == []
    assert f"wrote {tmp_path / 'out' / 'quickstart.png'}" in r.stdout


def test_out_is_where_it_says(tmp_path):
    script = copy_of_the_example(tmp_path)
    r = run(script, "--out", "target/quickstart.png", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "target" / "quickstart.png").exists()
    assert not (tmp_path / "out").exists()


def test_out_is_ignored_by_git():
    r = subprocess.run(
        ["git", "-C", ROOT, "check-ignore", "-q", "out/quickstart.png"], capture_output=True
    )
    if r.returncode == 128:
        pytest.skip("not a git checkout")
    assert r.returncode == 0, "out/ is not git-ignored"
