"""scripts/time_pipeline.py (``make timing``), whose outputs get committed: it refuses a tree whose code
or config is not committed, before running anything."""

from __future__ import annotations

import subprocess
import sys

from conftest import copy_checkout


def test_refuses_uncommitted_code_before_running_anything(tmp_path):
    root = copy_checkout(tmp_path / "project")
    git = ["git", "-c", "user.name=t", "-c", "user.email=t@t"]
    subprocess.run([*git, "init", "-q"], cwd=root, check=True)
    subprocess.run([*git, "add", "-A"], cwd=root, check=True)
    subprocess.run([*git, "commit", "-qm", "copy"], cwd=root, check=True)
    (root / "src/ddtp/scratch.py").write_text("x = 1\n")  # a file never committed
    res = subprocess.run(
        [sys.executable, "scripts/time_pipeline.py"], cwd=root, capture_output=True, text=True, timeout=300
    )
    assert res.returncode == 2, res.stdout + res.stderr
    (line,) = res.stderr.strip().splitlines()
    assert "src/ddtp/scratch.py" in line and "--allow-dirty" in line
    status = subprocess.run(["git", "status", "--porcelain"], cwd=root, capture_output=True, text=True).stdout
    assert status.strip() == "?? src/ddtp/scratch.py"  # nothing ran, nothing written
