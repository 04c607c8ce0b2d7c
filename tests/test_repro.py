"""The stage scheduler of `python -m ddtp.repro`, on made-up DAGs with a fake stage runner."""

from __future__ import annotations

import json
import os
import re
import sys
import threading
import time
from pathlib import Path

import pytest

from ddtp.repro import (
    Stage,
    downstream_closure,
    last_timing,
    path_lengths,
    run_dag,
    run_pinned,
    stop_running,
    upstream_closure,
)


def dag(**edges: str) -> dict[str, Stage]:
    """``a="b c"``: stage a depends on b and c; a name ending in ``_t`` is timed."""
    stages = {}
    for name, ups in edges.items():
        timed = name.endswith("_t")
        stages[name] = Stage(name, frozenset(ups.split()), timed)
    return stages


class Recorder:
    """A fake runner: each stage sleeps ``seconds[name]`` and records when it ran and on which cores."""

    def __init__(self, seconds: dict[str, float], fail: set[str] = frozenset()):
        self.seconds, self.fail = seconds, fail
        self.spans: dict[str, tuple[float, float, tuple[int, ...]]] = {}
        self.lock = threading.Lock()
        self.t0 = time.perf_counter()

    def __call__(self, name: str, cpus: tuple[int, ...]) -> tuple[int, str]:
        start = time.perf_counter() - self.t0
        time.sleep(self.seconds.get(name, 0.05))
        with self.lock:
            self.spans[name] = (start, time.perf_counter() - self.t0, cpus)
        return (1 if name in self.fail else 0), f"ran {name}\n"

    def overlap(self, a: str, b: str) -> bool:
        (s1, e1, _), (s2, e2, _) = self.spans[a], self.spans[b]
        return s1 < e2 and s2 < e1


#   a -> b -> d
#   a -> c -> d      e (independent)
DIAMOND = dict(a="", b="a", c="a", d="b c", e="")


def test_every_stage_runs_after_what_it_depends_on_and_independent_ones_side_by_side():
    stages = dag(**DIAMOND)
    rec = Recorder({"b": 0.3, "c": 0.3, "e": 0.2})
    report = run_dag(stages, rec, cpus=(0, 1))
    assert report.failed is None and set(report.outcomes) == set(stages)
    for name, st in stages.items():
        for up in st.upstream:
            assert rec.spans[up][1] <= rec.spans[name][0] + 1e-3, (up, name)
    assert rec.overlap("b", "c") and report.max_parallel == 2
    assert report.outcomes["d"].output == "ran d\n"
    # side by side each has one core of its own; serially the stages would take >= 0.8 s
    assert rec.spans["b"][2] != rec.spans["c"][2] and len(rec.spans["b"][2]) == 1
    assert report.total_s < 0.8


def test_a_stage_that_is_the_only_one_able_to_start_gets_every_core():
    rec = Recorder({})
    run_dag(dag(a="", b="a", c="b"), rec, cpus=(0, 1, 2, 3))
    assert all(rec.spans[n][2] == (0, 1, 2, 3) for n in "abc")


def test_timed_stages_run_alone_unless_told_otherwise():
    stages = dag(a="", b_t="a", c="a", d="a", e="b_t c d")
    rec = Recorder({"b_t": 0.2, "c": 0.2, "d": 0.2})
    run_dag(stages, rec, cpus=(0, 1))
    assert not rec.overlap("b_t", "c") and not rec.overlap("b_t", "d")
    assert rec.spans["b_t"][2] == (0, 1)
    assert rec.overlap("c", "d")
    rec = Recorder({"b_t": 0.2, "c": 0.2, "d": 0.2})
    run_dag(stages, rec, cpus=(0, 1), timed_alone=False)
    assert rec.overlap("b_t", "c") or rec.overlap("b_t", "d")


def test_a_stage_with_only_timed_ones_beside_it_gets_every_core():
    # after a: c (the longer path) could share only with the timed b_t, which runs alone
    rec = Recorder({})
    run_dag(dag(a="", b_t="a", c="a", c2="c"), rec, cpus=(0, 1))
    assert rec.spans["c"][2] == (0, 1) and not rec.overlap("c", "b_t")


def test_with_known_durations_only_stages_of_a_like_length_share_the_machine():
    seconds = {"long": 0.4, "short": 0.05}
    rec = Recorder(seconds)
    run_dag(dag(long="", short=""), rec, cpus=(0, 1), weights=seconds)
    assert rec.spans["long"][2] == (0, 1) and not rec.overlap("long", "short")
    seconds = {"p": 0.2, "q": 0.15}
    rec = Recorder(seconds)
    run_dag(dag(p="", q=""), rec, cpus=(0, 1), weights=seconds)
    assert rec.overlap("p", "q") and len(rec.spans["p"][2]) == 1


def test_a_waiting_timed_stage_lets_only_a_shorter_stage_take_the_free_core():
    # priorities a > t_t > b: a starts, t_t waits for it, b (shorter than what a has left) backfills
    seconds = {"a": 0.3, "t_t": 0.25, "b": 0.2}
    rec = Recorder(seconds)
    run_dag(dag(a="", t_t="", b=""), rec, cpus=(0, 1), weights=seconds)
    assert rec.overlap("a", "b")
    assert not rec.overlap("t_t", "a") and not rec.overlap("t_t", "b") and rec.spans["t_t"][2] == (0, 1)


def test_a_stage_runs_alone_when_what_would_share_with_it_is_too_short_or_must_wait():
    # r heads the longest path; the timed t_t comes next, so h (longer than r) would have to wait
    # for it and c alone is far shorter than r: r gets every core instead of one of them
    seconds = {"r": 0.3, "r2": 0.3, "t_t": 0.2, "t2": 0.15, "h": 0.31, "c": 0.06}
    rec = Recorder(seconds)
    run_dag(dag(r="", r2="r", t_t="", t2="t_t", h="", c=""), rec, cpus=(0, 1), weights=seconds)
    assert rec.spans["r"][2] == (0, 1)
    assert not any(rec.overlap("r", other) for other in ("t_t", "h", "c"))


def test_the_longest_remaining_path_starts_first():
    # x heads a long chain, y and z are short leaves: with one slot, x must go first
    stages = dag(x="", x2="x", x3="x2", y="", z="")
    assert path_lengths(stages, {})["x"] == 3.0
    assert path_lengths(stages, {"x3": 10.0})["x"] == 12.0
    rec = Recorder({})
    run_dag(stages, rec, cpus=(0,))
    assert min(rec.spans, key=lambda n: rec.spans[n][0]) == "x"


def test_a_failed_stage_stops_what_depends_on_it_and_every_later_start():
    stages = dag(**DIAMOND)
    rec = Recorder({"b": 0.05, "c": 0.3, "e": 0.05}, fail={"b"})
    report = run_dag(stages, rec, cpus=(0, 1))
    assert report.failed == "b"
    assert "d" not in rec.spans  # it depends on b
    assert "c" in rec.spans  # already running when b failed: finishes
    assert report.outcomes["b"].returncode == 1


def test_a_runner_exception_is_the_stage_failing():
    def boom(name, cpus):
        raise OSError("no such command")

    report = run_dag(dag(a=""), boom, cpus=(0,))
    assert report.failed == "a" and "no such command" in report.outcomes["a"].output


def test_closures_and_bad_arguments():
    stages = dag(**DIAMOND)
    assert downstream_closure(stages, ["b"]) == {"b", "d"}
    assert upstream_closure(stages, ["d"]) == {"a", "b", "c", "d"}
    with pytest.raises(KeyError):
        upstream_closure(stages, ["nope"])
    with pytest.raises(ValueError):
        run_dag(stages, Recorder({}), cpus=(0, 1), jobs=3)


def test_a_wide_stage_runs_alone_like_a_timed_one():
    rec = Recorder({"b": 0.2, "c": 0.2, "d": 0.2})
    run_dag(dag(a="", b="a", c="a", d="a"), rec, cpus=(0, 1), wide={"b"})
    assert rec.spans["b"][2] == (0, 1) and not rec.overlap("b", "c") and not rec.overlap("b", "d")


def test_the_last_timing_gives_the_weights_and_the_stages_that_used_every_core(tmp_path):
    f = tmp_path / "pipeline_timing.json"
    f.write_text(
        json.dumps(
            {
                "profile": "default",
                "stages": {"train": 100.0, "figures": 10.0},
                "stage_cpu_s": {"train": 190.0, "figures": 11.0},
            }
        )
    )
    assert last_timing("default", f) == ({"train": 100.0, "figures": 10.0}, {"train"})
    assert last_timing("smoke", f) == ({}, set())  # another profile's times say nothing
    assert last_timing("default", tmp_path / "none.json") == ({}, set())


def test_a_pinned_command_runs_on_its_cores_and_its_cpu_time_is_measured(tmp_path):
    burn = "import os, time\nt = time.process_time()\nwhile time.process_time() - t < 0.3: pass\nprint(sorted(os.sched_getaffinity(0)), os.environ['OMP_NUM_THREADS'])"
    core = sorted(os.sched_getaffinity(0))[-1]
    rc, out, cpu = run_pinned([sys.executable, "-c", burn], [core], tmp_path)
    assert rc == 0 and out.split() == [f"[{core}]", "1"]
    assert 0.3 <= cpu < 1.5  # the loop's 0.3 s plus the interpreter's start
    rc, _, _ = run_pinned([sys.executable, "-c", "raise SystemExit(3)"], [core], tmp_path)
    assert rc == 3


def test_an_interrupted_run_ends_the_stage_and_the_processes_it_started(tmp_path):
    """A stage whose command leaves a worker behind (as training's worker processes do): stop_running
    (what Ctrl-C or SIGTERM of python -m ddtp.repro calls) ends both, and the run returns at once."""
    script = "sleep 60 & echo $! > worker.pid; wait"
    result = {}
    t = threading.Thread(target=lambda: result.update(out=run_pinned(["/bin/sh", "-c", script], [0], tmp_path)))
    t.start()
    for _ in range(100):
        if (tmp_path / "worker.pid").is_file() and (tmp_path / "worker.pid").read_text().strip():
            break
        time.sleep(0.05)
    worker = int((tmp_path / "worker.pid").read_text())
    t0 = time.perf_counter()
    assert stop_running() == 1
    t.join(10)
    assert not t.is_alive() and time.perf_counter() - t0 < 5
    assert result["out"][0] != 0  # the stage failed: it was stopped
    time.sleep(0.2)
    status = Path(f"/proc/{worker}/status")
    state = status.read_text().split("State:")[1].split()[0] if status.is_file() else "gone"
    assert state in ("gone", "Z"), state  # the worker ended too (a zombie until its new parent reaps it)
    assert stop_running() == 0


def test_a_toy_dvc_project_runs_side_by_side_and_then_is_up_to_date(tmp_path):
    import subprocess

    def sh(*args):
        return subprocess.run([sys.executable, *args], cwd=tmp_path, capture_output=True, text=True)

    assert sh("-m", "dvc", "init", "--no-scm", "-q").returncode == 0
    # mk.py OUT [IN ...]: OUT holds the inputs' text, or its own name without inputs
    (tmp_path / "mk.py").write_text(
        "import sys\nout, *ins = sys.argv[1:]\nopen(out, 'w').write(''.join(open(f).read() for f in ins) or out[0])\n"
    )
    (tmp_path / "dvc.yaml").write_text(
        "stages:\n"
        "  a: {cmd: python mk.py a.txt, deps: [mk.py], outs: [a.txt]}\n"
        "  b: {cmd: python mk.py b.txt, deps: [mk.py], outs: [b.txt]}\n"
        "  c: {cmd: python mk.py c.txt a.txt b.txt, deps: [mk.py, a.txt, b.txt], outs: [c.txt]}\n"
        "  d: {cmd: cp a.txt d.txt, deps: [a.txt], outs: [d.txt]}\n"
    )
    first = sh("-m", "ddtp.repro")
    assert first.returncode == 0, first.stdout + first.stderr
    assert (tmp_path / "c.txt").read_text() == "ab" and (tmp_path / "d.txt").read_text() == "a"
    assert set(re.findall(r"Running stage '([^']+)'", first.stdout)) == {"a", "b", "c", "d"}
    again = sh("-m", "dvc", "repro")  # the lock it wrote is the one dvc repro expects
    assert "Running stage" not in again.stdout and again.returncode == 0
    assert "up to date" in sh("-m", "ddtp.repro").stdout
    # a change that writes the same bytes: the stages that read mk.py rerun, d (reading only a.txt) does not
    with open(tmp_path / "mk.py", "a") as f:
        f.write("# a comment\n")
    refactor = sh("-m", "ddtp.repro")
    assert set(re.findall(r"Running stage '([^']+)'", refactor.stdout)) == {"a", "b", "c"}, refactor.stdout
    assert "Stage 'd' didn't change, skipping" in refactor.stdout
    assert "up to date" in sh("-m", "dvc", "status").stdout
    bad = sh("-m", "ddtp.repro", "nope")
    assert bad.returncode == 2 and bad.stderr.strip().splitlines() == ["error: no stage 'nope' in the DAG"]
    (tmp_path / "dvc.yaml").write_text("stages:\n  a: {cmd: [\n")
    bad = sh("-m", "ddtp.repro")
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1 and "dvc.yaml" in bad.stderr


def test_the_lock_writer_writes_the_bytes_dvc_writes_and_rereads_a_file_changed_under_it(tmp_path, monkeypatch):
    import subprocess

    from dvc.repo import Repo

    from ddtp.repro import LockWriter

    assert subprocess.run([sys.executable, "-m", "dvc", "init", "--no-scm", "-q"], cwd=tmp_path).returncode == 0
    (tmp_path / "params.yaml").write_text(
        "a: {tol: 1.0e-05, sizes: [1, 2.5, 3], name: 'x: y', on: true}\nb: {seed: 0, note: null}\n"
    )
    (tmp_path / "mk.py").write_text("import sys\nfor f in sys.argv[1:]:\n    open(f, 'w').write('{}')\n")
    (tmp_path / "dvc.yaml").write_text(
        "stages:\n"
        "  a: {cmd: python mk.py a.txt, deps: [mk.py], params: [a], outs: [a.txt]}\n"
        "  b: {cmd: python mk.py b.txt, deps: [mk.py, a.txt], params: [b.seed, a.sizes], outs: [b.txt]}\n"
        "  c: {cmd: python mk.py c.txt m.json, deps: [b.txt], outs: [c.txt], metrics: [{m.json: {cache: false}}]}\n"
    )
    done = subprocess.run([sys.executable, "-m", "dvc", "repro"], cwd=tmp_path, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
    lock = tmp_path / "dvc.lock"
    dvc_bytes = lock.read_bytes()
    lock.unlink()
    writer = LockWriter()
    monkeypatch.chdir(tmp_path)  # as ddtp.repro runs, in the project's root
    repo = Repo(str(tmp_path))
    try:
        stages = {st.name: st for st in repo.index.stages}
        assert set(stages) == {"a", "b", "c"}, list(stages)
        for name in ("a", "b"):  # one write per stage, as dvc repro writes them, from the document kept
            stages[name].save()
            writer.dump(stages[name].dvcfile, [stages[name]])
        # someone else writes the file meanwhile: the next write starts from what they wrote
        text = lock.read_text()
        lock.write_text(text.replace("schema: '2.0'", "schema: '2.0'\n# theirs"))
        stages["c"].save()
        writer.dump(stages["c"].dvcfile, [stages["c"]])
    finally:
        repo.close()
    assert "# theirs" in lock.read_text()
    assert lock.read_bytes().replace(b"\n# theirs", b"") == dvc_bytes
