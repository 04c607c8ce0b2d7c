"""ddtp.cli: the library's argument errors become config-key errors only where a stage says so."""

from __future__ import annotations

import pytest

from ddtp.cli import config_keys
from ddtp.errors import ArgumentError, ConfigError


def test_config_keys_names_the_key_of_a_mapped_argument():
    with pytest.raises(ConfigError) as info:
        with config_keys(rect="drone.planners.square_wave.rect"):
            raise ArgumentError("rect", "square wave leaves C_free")
    assert str(info.value) == "config key 'drone.planners.square_wave.rect': square wave leaves C_free"
    assert isinstance(info.value.__cause__, ArgumentError)


def test_config_keys_leaves_other_arguments_and_errors_alone():
    with pytest.raises(ArgumentError, match="argument 'y'"):
        with config_keys(rect="drone.planners.square_wave.rect"):
            raise ArgumentError("y", "the measured output must be finite")
    with pytest.raises(KeyError):
        with config_keys(rect="x"):
            raise KeyError("rect")


STAGE = """
import atexit, sys, threading, time
from ddtp.cli import stage_main

def run(cfg, ctx):
    with open(ctx.out("out.txt"), "w") as f:
        f.write(f"threads {cfg.threads}")
    print("to stdout", flush=False)
    atexit.register(lambda: print("atexit ran"))
    threading.Thread(target=lambda: (time.sleep(0.3), print("thread joined"))).start()

if __name__ == "__main__":
    stage_main(run, "toy", __file__)
    print("never reached")
"""


def test_a_stage_that_succeeds_ends_as_python_ends_without_the_teardown(tmp_path):
    """exit code 0, its files written, its threads joined, atexit handlers run and stdout flushed; the code
    after stage_main does not run (os._exit: the modules are not torn down)."""
    import subprocess
    import sys

    from conftest import ROOT

    (tmp_path / "stages").mkdir()
    (tmp_path / "conf").symlink_to(ROOT / "conf")
    (tmp_path / "params.yaml").symlink_to(ROOT / "params.yaml")
    (tmp_path / "stages" / "toy.py").write_text(STAGE)
    res = subprocess.run(
        [sys.executable, "stages/toy.py", "profile=smoke", "threads=1"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "out.txt").read_text() == "threads 1"
    assert res.stdout.splitlines() == ["to stdout", "thread joined", "atexit ran"]
