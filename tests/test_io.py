"""ddtp.io: a stage killed with SIGKILL in the middle of writing leaves nothing that DVC or the next
stage takes as valid, and the rerun completes."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap

WRITER = textwrap.dedent(
    """
    import sys, time
    from ddtp.io import atomic_path
    with atomic_path("out/data.bin") as tmp:
        with open(tmp, "wb") as fh:
            fh.write(b"x" * 5_000_000)       # half of it
            fh.flush()
            if sys.argv[1:] == ["hang"]:
                print("half written", flush=True)
                time.sleep(120)               # killed here
            fh.write(b"y" * 5_000_000)
    """
)


def dvc(root, *args, check=True):
    return subprocess.run([sys.executable, "-m", "dvc", *args], cwd=root, capture_output=True, text=True, check=check)


def test_a_stage_killed_mid_write_is_not_taken_as_done_and_reruns(tmp_path):
    root = tmp_path
    subprocess.run(["git", "init", "-q"], cwd=root, check=True)
    dvc(root, "init", "-q")
    (root / "write.py").write_text(WRITER)
    (root / "dvc.yaml").write_text(
        f"stages:\n  write:\n    cmd: {sys.executable} write.py ${{mode}}\n    deps: [write.py]\n    outs: [out]\n"
    )
    (root / "params.yaml").write_text("mode: hang\n")
    repro = subprocess.Popen(
        [sys.executable, "-m", "dvc", "repro"], cwd=root, stdout=subprocess.PIPE, text=True, start_new_session=True
    )
    for line in repro.stdout:  # wait until the stage is in the middle of its write
        if "half written" in line:
            break
    os.killpg(repro.pid, signal.SIGKILL)  # the stage and DVC with it, as a power cut would
    repro.wait(timeout=30)
    assert not (root / "out" / "data.bin").exists()  # no half file under the output's name
    assert [p.name for p in (root / "out").iterdir()] == [next((root / "out").iterdir()).name]
    assert next((root / "out").iterdir()).name.endswith(".tmp")  # only the temporary, never renamed
    status = json.loads(dvc(root, "status", "--json").stdout)
    assert "write" in status  # DVC does not take it as done
    (root / "params.yaml").write_text("mode: finish\n")  # the same stage, not hanging this time
    dvc(root, "repro")
    assert (root / "out" / "data.bin").stat().st_size == 10_000_000
    assert [p.name for p in (root / "out").iterdir()] == ["data.bin"]  # DVC cleared the output before the rerun
    assert json.loads(dvc(root, "status", "--json").stdout) == {}
