"""Report and sweep folders under kills: no instant leaves a folder missing or half written."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from tests.conftest import ROOT

CHILD = textwrap.dedent("""
    import os, signal, sys
    from pathlib import Path
    from sizing import files

    root, step, sig = Path(sys.argv[1]), int(sys.argv[2]), getattr(signal, sys.argv[3])
    count = [0]

    def stop_before(fn):
        def call(*args, **kw):
            count[0] += 1
            if count[0] == step:
                os.kill(os.getpid(), sig)
            return fn(*args, **kw)
        return call

    staging = root / f".tmp-s-{os.getpid()}-x"
    staging.mkdir()
    (staging / "sweep.json").write_text("new")
    for name in ("rename", "replace", "symlink"):   # every file-system step of the swap
        setattr(os, name, stop_before(getattr(os, name)))
    files.swap_into_place(staging, root / "s")
    print(count[0])
""")


def _run(root: Path, step: int, sig: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", CHILD, str(root), str(step), sig], cwd=ROOT, capture_output=True, text=True, timeout=60
    )


@pytest.mark.unit
@pytest.mark.parametrize("sig", ["SIGKILL", "SIGTERM"])
def test_a_kill_at_any_step_of_the_swap_leaves_the_old_or_the_new_folder(tmp_path, sig):
    """The swap's every file-system step (rename to a version, new link, link renamed over
    the old one) is a point where the child kills itself: the sweep folder reads complete,
    old or new, and the next run's clean-up leaves the link and its version only."""
    from sizing.files import clean_leftovers, swap_into_place

    probe = tmp_path / "probe"
    probe.mkdir()
    done = _run(probe, 0, sig)
    assert done.returncode == 0, done.stderr
    steps = int(done.stdout)
    assert steps >= 3
    for step in range(1, steps + 1):
        root = tmp_path / f"step{step}"
        root.mkdir()
        first = root / ".tmp-first"
        first.mkdir()
        (first / "sweep.json").write_text("old")
        swap_into_place(first, root / "s")
        killed = _run(root, step, sig)
        assert killed.returncode < 0, (step, killed.stderr)  # it did die at that step
        assert (root / "s" / "sweep.json").read_text() in ("old", "new"), step
        clean_leftovers(root)
        kept = sorted(p.name for p in root.iterdir())
        assert kept == sorted(["s", os.readlink(root / "s")]), (step, kept)
