"""ddtp.stage_server: a stage command forked from a warm interpreter behaves as `python script.py`."""

from __future__ import annotations

import os
import sys
import threading
import time
from pathlib import Path

import pytest

from ddtp.repro import stop_running
from ddtp.stage_server import StageServer, python_script


@pytest.mark.parametrize(
    "cmd, argv",
    [
        ("python stages/sysid.py profile=smoke", ["stages/sysid.py", "profile=smoke"]),
        ("python stages/train.py train.datasets=[gen1,gen2]", ["stages/train.py", "train.datasets=[gen1,gen2]"]),
        ("python 'a b.py' \"x=1 2\"", ["a b.py", "x=1 2"]),
        ("python -m ddtp.repro", None),  # a module, not a script
        ("python x.py > log", None),  # a redirection
        ("python x.py && echo", None),
        ("python x.py a=$HOME", None),  # an expansion
        ("python x.py +a={b:1,c:2}", None),  # braces: bash would expand them
        ("cp a b", None),
        ("python x.py 'open", None),  # unbalanced quote
    ],
)
def test_which_commands_go_to_the_server(tmp_path, cmd, argv):
    assert python_script(cmd, tmp_path) == argv


def test_a_pattern_that_names_a_file_stays_with_the_shell(tmp_path):
    (tmp_path / "x1").write_text("")
    assert python_script("python s.py x[12]", tmp_path) is None
    assert python_script("python s.py y[12]", tmp_path) == ["s.py", "y[12]"]


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    s = StageServer(1, tmp_path_factory.mktemp("scratch"))
    yield s
    s.close()


SCRIPT = """
import atexit, os, sys, threading, time
import helper  # a module beside the script: its folder is first on sys.path, as with python script.py
print("argv", sys.argv[1:], "cwd", os.getcwd() == os.environ["WANT_CWD"], "name", __name__)
print("threads", os.environ["OMP_NUM_THREADS"], "stdin", repr(sys.stdin.read()))
print("to stderr", file=sys.stderr)
atexit.register(lambda: print("atexit ran"))
threading.Thread(target=lambda: (time.sleep(0.3), print("thread joined"))).start()
sys.exit(int(sys.argv[1]))
"""


def test_a_script_runs_as_python_runs_it(server, tmp_path):
    (tmp_path / "s.py").write_text(SCRIPT)
    (tmp_path / "helper.py").write_text("")
    rc, out, cpu = server.run(["s.py", "3", "b=[1,2]"], [0], tmp_path, {"WANT_CWD": str(tmp_path)})
    assert rc == 3
    lines = out.splitlines()
    assert lines[0] == "argv ['3', 'b=[1,2]'] cwd True name __main__"
    assert lines[1] == "threads 1 stdin ''"
    assert "to stderr" in lines and lines[-2:] == ["thread joined", "atexit ran"]
    assert 0 <= cpu < 5


def test_a_failing_script_exits_1_with_its_traceback(server, tmp_path):
    (tmp_path / "bad.py").write_text("def f():\n    raise ValueError('boom')\nf()\n")
    rc, out, _ = server.run(["bad.py"], [0], tmp_path, {})
    assert rc == 1 and "Traceback" in out and "ValueError: boom" in out


def test_children_run_side_by_side_and_their_cpu_is_counted(server, tmp_path):
    (tmp_path / "burn.py").write_text(
        "import time\nt = time.process_time()\nwhile time.process_time() - t < 0.3: pass\n"
    )
    res = []
    threads = [
        threading.Thread(target=lambda: res.append(server.run(["burn.py"], [0], tmp_path, {}))) for _ in range(2)
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join(30)
    assert [r[0] for r in res] == [0, 0] and all(0.3 <= r[2] < 1.5 for r in res), res


def test_stop_running_ends_a_warm_stage(server, tmp_path):
    from ddtp import repro

    (tmp_path / "slow.py").write_text("import time\ntime.sleep(60)\n")
    result = {}
    t = threading.Thread(
        target=lambda: result.update(
            out=server.run(["slow.py"], [0], tmp_path, {}, repro._RUNNING.add, repro._RUNNING.discard)
        )
    )
    t.start()
    for _ in range(200):
        if repro._RUNNING:
            break
        time.sleep(0.05)
    t0 = time.perf_counter()
    assert stop_running() == 1
    t.join(10)
    assert not t.is_alive() and time.perf_counter() - t0 < 5
    assert result["out"][0] == -15  # ended by SIGTERM
    assert not repro._RUNNING


def test_the_server_preloads_what_the_stages_import(server, tmp_path):
    (tmp_path / "mods.py").write_text(
        "import sys\nprint(all(m in sys.modules for m in ('torch', 'mlflow', 'casadi')))\n"
    )
    rc, out, _ = server.run(["mods.py"], [0], tmp_path, {})
    assert rc == 0 and out.strip() == "True"
    assert Path(sys.executable).exists()


@pytest.mark.parametrize("code, rc", [("None", 0), ("0", 0), ("7", 7), ("'a message'", 1)])
def test_sys_exit_codes_as_the_interpreter_maps_them(server, tmp_path, code, rc):
    (tmp_path / "ex.py").write_text(f"import sys\nsys.exit({code})\n")
    got, out, _ = server.run(["ex.py"], [0], tmp_path, {})
    assert got == rc and (out.strip() == "a message") == (rc == 1)


def test_a_child_skips_the_teardown_of_the_preloaded_modules(server, tmp_path):
    """An empty script costs the child well under the 1.6 s of CPU that tearing torch, MLflow and
    CasADi down takes (measured here); what a script wrote to a closed file is there."""
    (tmp_path / "empty.py").write_text("open('done.txt', 'w').write('x')\n")
    rc, _, cpu = server.run(["empty.py"], [0], tmp_path, {})
    assert rc == 0 and (tmp_path / "done.txt").read_text() == "x" and cpu < 0.5


def test_a_python_of_another_environment_runs_cold(tmp_path, monkeypatch):
    """WarmStages forks only for the python of its own environment: another one's packages may differ."""
    import shutil

    from ddtp.repro import WarmStages

    warm = WarmStages()
    try:
        other = tmp_path / "other-venv" / "bin"
        monkeypatch.setattr(shutil, "which", lambda name, *a, **k: str(other / name))
        assert warm.run("python x.py", (0,), tmp_path, {}) is None
        assert not warm._servers  # nothing started
    finally:
        warm.close()


def test_stderr_apart_from_stdout_when_asked(server, tmp_path):
    (tmp_path / "two.py").write_text("import sys\nprint('out line')\nprint('err line', file=sys.stderr)\nsys.exit(2)\n")
    err = tmp_path / "err.log"
    rc, out, _ = server.run(["two.py"], [0], tmp_path, {}, stderr=err)
    assert rc == 2 and out.splitlines() == ["out line"] and err.read_text().splitlines() == ["err line"]
    rc, out, _ = server.run(["two.py"], [0], tmp_path, {})  # without: both in the output
    assert rc == 2 and sorted(out.splitlines()) == ["err line", "out line"]


def test_a_warm_script_past_its_timeout_raises_as_subprocess_run_does(warm_python, tmp_path):
    import subprocess

    (tmp_path / "hang.py").write_text(
        "import sys, time\nprint('started', file=sys.stderr, flush=True)\ntime.sleep(60)\n"
    )
    t0 = time.perf_counter()
    with pytest.raises(subprocess.TimeoutExpired):
        warm_python.run(["hang.py"], tmp_path, timeout=1.0)
    assert time.perf_counter() - t0 < 30


def test_exiting_without_the_teardown_flushes_what_c_printed(tmp_path):
    """C's stdio buffer (IPOPT's and CasADi's prints) reaches the file before ``os._exit``."""
    import subprocess

    code = (
        "import ctypes\nfrom ddtp.stage_server import exit_without_teardown\n"
        "ctypes.CDLL(None).printf(b'from C\\n')\nprint('from Python')\nexit_without_teardown(3)\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}  # which unbuffers C's stdout too
    with open(tmp_path / "out.txt", "w") as out:
        rc = subprocess.run([sys.executable, "-c", code], stdout=out, env=env, timeout=60).returncode
    assert rc == 3 and sorted((tmp_path / "out.txt").read_text().splitlines()) == ["from C", "from Python"]
