"""``dvc repro`` with independent stages side by side: ``python -m ddtp.repro [-j N] [-f] [targets ...]``.

DVC runs one stage at a time; most of this DAG's stages use one core for their imports, figures
and serial steps, so on a 2-core laptop half the machine waits.  This module is a scheduler that
runs independent stages side by side and does, around each stage's command, what ``dvc repro``
does (:func:`dvc_runner`: the outputs removed before, ``dvc commit`` after), in this process: a
``dvc repro`` process per stage (DVC's documented way to run stages in parallel) spent about 3 s
of each stage starting and reading the DAG, and waited for the repository lock.

- the DAG is DVC's own (``Repo.index.graph``); the stages to run are the changed ones
  (``dvc status``) and everything downstream of them, or every stage with ``--force``; as with
  ``dvc repro``, a downstream stage whose inputs came out byte for byte the same is skipped when its
  turn comes (a refactor reruns the stages whose code it touched, not the DAG below them);
- a stage starts once every stage it
  depends on has finished; at most ``jobs`` run at once (one per core by default), longest
  remaining path first (the path lengths from the last ``make timing`` of the same profile, else
  one per stage); each runs on its own share of the cores, or on all of them when no stage of a
  like length can run beside it (:func:`run_dag`);
- a stage marked ``meta: {timed: true}`` in ``dvc.yaml`` (it measures a time or a speed that
  ``reports/benchmarks.md`` reports) runs alone, so its timings are its own (``--all-parallel``
  drops that, for runs whose timings nobody reads, such as the tests' smoke DAG), and so does a
  stage that the last ``make timing`` measured using more than 1.5 cores;
- a failed stage stops the run (no new stage starts, the running ones finish) with exit code 1.

- a stage command ``python <script.py> [args]`` is forked from an interpreter that has imported
  torch, MLflow, CasADi and Hydra once (:mod:`ddtp.stage_server`; ``--cold`` starts each as a new
  process, as ``dvc repro`` does), saving each stage 4-5 s of CPU (imports and teardown).

The result is the one ``dvc repro`` gives: the same commands on the same inputs, the same
``dvc.lock`` (a plain ``dvc repro`` afterwards finds nothing to do).  Each stage's output is printed
in one piece when it ends.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterable, Mapping
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ddtp.parallel import THREAD_VARIABLES, cores


@dataclass(frozen=True)
class Stage:
    """A node of the DAG: its DVC address, the stages it depends on, and whether it runs alone."""

    name: str
    upstream: frozenset[str] = frozenset()
    timed: bool = False


@dataclass(frozen=True)
class Outcome:
    """How one stage's run ended: exit code, its merged stdout/stderr, start and end (s since the
    run began), and the CPU seconds it used (its processes', user + system; ``None`` if unknown)."""

    returncode: int
    output: str
    start_s: float
    end_s: float
    cpu_s: float | None = None

    @property
    def wall_s(self) -> float:
        return self.end_s - self.start_s


@dataclass
class RunReport:
    """What :func:`run_dag` did: each stage's outcome in the order they ended, the wall time of
    the whole run, the most stages that ran at once, and the stage that failed (if any)."""

    outcomes: dict[str, Outcome] = field(default_factory=dict)
    total_s: float = 0.0
    max_parallel: int = 0
    failed: str | None = None

    @property
    def stage_s(self) -> dict[str, float]:
        return {name: o.wall_s for name, o in self.outcomes.items()}

    @property
    def stage_cpu_s(self) -> dict[str, float]:
        return {name: o.cpu_s for name, o in self.outcomes.items() if o.cpu_s is not None}

    def top(self, n: int = 5) -> list[tuple[str, float]]:
        """The ``n`` slowest stages, slowest first."""
        return sorted(self.stage_s.items(), key=lambda kv: -kv[1])[:n]


def downstream_closure(stages: Mapping[str, Stage], seeds: Iterable[str]) -> set[str]:
    """``seeds`` and every stage that depends on one of them, directly or not."""
    below: dict[str, set[str]] = {name: set() for name in stages}
    for s in stages.values():
        for u in s.upstream:
            below.setdefault(u, set()).add(s.name)
    out: set[str] = set()
    todo = [s for s in seeds if s in stages]
    while todo:
        s = todo.pop()
        if s not in out:
            out.add(s)
            todo.extend(below.get(s, ()))
    return out


def upstream_closure(stages: Mapping[str, Stage], seeds: Iterable[str]) -> set[str]:
    """``seeds`` and every stage they depend on, directly or not."""
    out: set[str] = set()
    todo = list(seeds)
    while todo:
        s = todo.pop()
        if s not in out:
            if s not in stages:
                raise KeyError(f"no stage {s!r} in the DAG")
            out.add(s)
            todo.extend(stages[s].upstream)
    return out


def path_lengths(stages: Mapping[str, Stage], weights: Mapping[str, float]) -> dict[str, float]:
    """Each stage's longest path to the end of the DAG: its weight plus the longest of the stages
    that depend on it (the critical-path priority of list scheduling)."""
    below: dict[str, list[str]] = {name: [] for name in stages}
    for s in stages.values():
        for u in s.upstream:
            if u in below:
                below[u].append(s.name)
    memo: dict[str, float] = {}

    def length(name: str) -> float:
        if name not in memo:
            memo[name] = weights.get(name, 1.0) + max((length(d) for d in below[name]), default=0.0)
        return memo[name]

    for name in stages:
        length(name)
    return memo


def run_dag(
    stages: Mapping[str, Stage],
    run: Callable[[str, tuple[int, ...]], tuple],
    cpus: Iterable[int],
    jobs: int = 0,
    weights: Mapping[str, float] | None = None,
    timed_alone: bool = True,
    wide: Iterable[str] = (),
    on_start: Callable[[str, tuple[int, ...]], None] | None = None,
    on_end: Callable[[str, Outcome], None] | None = None,
) -> RunReport:
    """Run every stage of ``stages`` after the ones it depends on, up to ``jobs`` at once, each on its own cores.

    List scheduling, longest remaining path first.  A stage gets ``len(cpus) // jobs`` of the
    cores when it shares the machine, and all of them, running alone, when nothing runs and no
    other ready stage may share with it (none can become ready before it ends) or, with known
    durations (``weights``), when it is more than twice as long as the others ready beside it.  A
    free core beside running stages takes the first ready stage that is at most twice as long as
    what they have left (a long stage on a share would run on for long after them on half the
    machine; it waits for every core).  With ``timed_alone`` a ``timed`` stage runs alone: the
    running stages finish first, and meanwhile a free core takes only a stage expected to end
    before them (backfilling), so the timed stage is not put off.  Without ``weights`` the stages
    share the machine as they come.

    Parameters
    ----------
    stages
        The stages to run; an ``upstream`` name outside ``stages`` counts as done.
    run
        ``run(name, cpus) -> (exit code, output[, cpu seconds])``: runs one stage on the cores
        ``cpus`` (called from worker threads).
    cpus
        The cores to spread the stages over.
    jobs
        How many stages may run at once: 1 to ``len(cpus)`` (0: ``len(cpus)``).
    weights
        Expected seconds per stage for the priority (missing: 1).
    timed_alone
        Whether a ``timed`` stage runs with no other stage beside it.
    wide
        Stages that use every core themselves (their pieces spread over worker processes): they
        run alone as a timed stage does, since on a share they would only slow down.
    on_start, on_end
        Called in the scheduling thread when a stage starts (with its cores) and when it ends.
    """
    cpus = tuple(cpus)
    wide = set(wide)
    jobs = jobs or len(cpus)
    if not 1 <= jobs <= len(cpus):
        raise ValueError(f"jobs must be 1 to {len(cpus)} (one stage per core at most), got {jobs}")
    width = len(cpus) // jobs
    weights = weights or {}
    prio = path_lengths(stages, weights)

    def expect(name: str) -> float:
        return weights.get(name, 1.0)

    def known(*names: str) -> bool:  # durations to compare (else stages share the machine as they come)
        return all(n in weights for n in names)

    def fits(name: str, left: float, draining: bool, *others: str) -> bool:
        """Whether ``name`` may take a free core beside ``others``, which have ``left`` s to go."""
        if draining and expect(name) > left:
            return False  # a timed stage waits for them: only a stage that ends before them
        # on its share a much longer stage would run on for long after them on part of the machine
        return not known(name, *others) or expect(name) <= 2.0 * max(left, 0.0)

    report = RunReport()
    pending = set(stages)
    done: set[str] = set()
    free = list(cpus)
    running: dict[Future, tuple[str, float, tuple[int, ...], bool]] = {}  # name, start, cores, alone
    t0 = time.perf_counter()

    def work(name: str, mine: tuple[int, ...]) -> tuple:
        try:
            return run(name, mine)
        except Exception as exc:  # noqa: BLE001 - reported as the stage's failure
            return 1, f"{type(exc).__name__}: {exc}\n"

    def shares(name: str) -> bool:  # may run beside other stages
        return not (timed_alone and stages[name].timed) and name not in wide

    def start(name: str, mine: tuple[int, ...], alone: bool) -> None:
        del free[: len(mine)]
        pending.discard(name)
        running[pool.submit(work, name, mine)] = (name, time.perf_counter() - t0, mine, alone)
        report.max_parallel = max(report.max_parallel, len(running))
        if on_start is not None:
            on_start(name, mine)

    with ThreadPoolExecutor(max_workers=jobs) as pool:
        while True:
            if report.failed is None:
                ready = sorted(
                    (s for s in pending if all(u in done or u not in stages for u in stages[s].upstream)),
                    key=lambda s: (-prio[s], s),
                )
                draining = False
                for name in ready:
                    if len(running) >= jobs or any(alone for *_, alone in running.values()):
                        break
                    if not shares(name):
                        if running:
                            draining = True  # it waits for the running stages; backfill meanwhile
                            continue
                        start(name, tuple(free), alone=True)
                        continue
                    now = time.perf_counter() - t0
                    if running:
                        left = max(began + expect(n) - now for n, began, *_ in running.values())
                        if fits(name, left, draining, *(n for n, *_ in running.values())):
                            start(name, tuple(free[:width]), alone=False)
                        continue
                    beside, drain = [], False  # who would take the other cores: the same test
                    for other in ready[ready.index(name) + 1 :]:
                        if len(beside) == jobs - 1:
                            break
                        if not shares(other):
                            drain = True
                        elif fits(other, expect(name), drain, name):
                            beside.append(other)
                    if not beside or (known(name, *beside) and expect(name) > 2.0 * sum(expect(b) for b in beside)):
                        start(name, tuple(free), alone=True)  # no other stage of a like length to share with
                    else:
                        start(name, tuple(free[:width]), alone=False)
            if not running:
                break
            finished, _ = wait(list(running), return_when=FIRST_COMPLETED)
            for fut in finished:
                name, began, mine, _ = running.pop(fut)
                free.extend(mine)
                free.sort()
                rc, output, *cpu = fut.result()
                outcome = Outcome(rc, output, began, time.perf_counter() - t0, cpu[0] if cpu else None)
                report.outcomes[name] = outcome
                if on_end is not None:
                    on_end(name, outcome)
                if rc == 0:
                    done.add(name)
                elif report.failed is None:
                    report.failed = name
    report.total_s = time.perf_counter() - t0
    return report


# --- DVC -------------------------------------------------------------------------------------


def dvc_stages(root: Path) -> dict[str, Stage]:
    """The DAG of the DVC project at ``root``, as DVC builds it (``Repo.index.graph``: an edge
    from a stage to each stage whose outputs it reads)."""
    from dvc.repo import Repo

    with Repo(str(root)) as repo:
        graph = repo.index.graph
        return {
            st.addressing: Stage(
                st.addressing,
                frozenset(u.addressing for u in graph.successors(st)),
                bool((getattr(st, "meta", None) or {}).get("timed", False)),
            )
            for st in graph.nodes
        }


def dvc_changed(root: Path) -> set[str]:
    """The stages ``dvc status`` reports as changed (their own dependencies or outputs differ from ``dvc.lock``)."""
    res = subprocess.run([sys.executable, "-m", "dvc", "status", "--json"], cwd=root, capture_output=True, text=True)
    if res.returncode != 0:
        raise RuntimeError(f"dvc status failed ({res.returncode}): {res.stderr.strip()}")
    text = res.stdout.strip()
    return set(json.loads(text[text.index("{") :]) if "{" in text else {})


def last_timing(profile: str, metrics_file: Path) -> tuple[dict[str, float], set[str]]:
    """From the last ``make timing`` of ``profile``: each stage's wall seconds (the priorities) and
    the stages that used more than 1.5 cores on average (their CPU seconds over their wall
    seconds: they run alone); ``({}, set())`` when there is none."""
    try:
        data = json.loads(metrics_file.read_text())
    except (OSError, ValueError):
        return {}, set()
    if data.get("profile") != profile:
        return {}, set()
    wall, cpu = dict(data.get("stages", {})), data.get("stage_cpu_s", {})
    return wall, {s for s, c in cpu.items() if wall.get(s) and c / wall[s] > 1.5}


_RUNNING: set[int] = set()  # the process groups of the stage commands running now (stop_running ends them)


def stop_running(sig: int = signal.SIGTERM) -> int:
    """Send ``sig`` to every running stage command's process group: the command and whatever it
    started (a training stage's worker processes, which would otherwise run on after Ctrl-C and hold
    its output pipe open).  Returns how many groups were signalled."""
    n = 0
    for pgid in list(_RUNNING):
        try:
            os.killpg(pgid, sig)
            n += 1
        except ProcessLookupError:
            pass
    return n


def run_pinned(
    cmd: list[str], cpus: Iterable[int], cwd: Path, env: Mapping[str, str] | None = None
) -> tuple[int, str, float]:
    """Run ``cmd`` in ``cwd`` on the cores ``cpus`` (its affinity mask, which :func:`ddtp.parallel.cores`
    and its worker processes inherit) with the BLAS/OpenMP pools sized to them (an idle pool thread
    spins on a core another stage needs) and ``env`` added to the environment.  Returns its exit code,
    merged stdout/stderr, and the CPU seconds (user + system) of it and of the processes it waited for.
    It runs in a process group of its own, which :func:`stop_running` ends."""
    cpus = sorted(set(cpus))
    pin = f"import os; os.sched_setaffinity(0, {set(cpus)!r}); os.execvp({cmd[0]!r}, {cmd!r})"
    argv = [sys.executable, "-c", pin] if hasattr(os, "sched_setaffinity") else cmd
    env = {**os.environ, **{v: str(len(cpus)) for v in THREAD_VARIABLES}, **(env or {})}
    proc = subprocess.Popen(
        argv, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True
    )
    _RUNNING.add(proc.pid)
    try:
        assert proc.stdout is not None
        output = proc.stdout.read()
        proc.stdout.close()
        _, status, usage = os.wait4(proc.pid, 0)
    finally:
        _RUNNING.discard(proc.pid)
    proc.returncode = os.waitstatus_to_exitcode(status)
    return proc.returncode, output, usage.ru_utime + usage.ru_stime


def timing_hints(root: Path) -> tuple[dict[str, float], set[str]]:
    """:func:`last_timing` for the profile in ``params.yaml`` (``({}, set())`` if it cannot be read:
    the hints only order and place the stages)."""
    try:
        from ddtp.config import load, read_profile

        profile = read_profile(root)
        cfg = load(root, [f"profile={profile}"])
        return last_timing(profile, root / cfg.paths.metrics_dir / "pipeline_timing.json")
    except Exception:  # noqa: BLE001 - without them every stage weighs 1 and may share the machine
        return {}, set()


class LockWriter:
    """``dvc.lock`` written as DVC's ``Lockfile.dump_stages`` writes it (the stages' entries of
    ``dvc.stage.serialize.to_lockfile`` into its ruamel round-trip document, dumped by DVC's
    ``dump_yaml``), keeping that document between writes: DVC parses the whole file again at every
    write (ruamel's pure-Python round trip, about 60 % of a write's 2-3 s at 8,000 lines), though
    nothing but this run changes it.  A file that changed since the last write (its size or mtime)
    is parsed again."""

    def __init__(self) -> None:
        self._docs: dict[str, tuple[tuple[int, int] | None, Any]] = {}  # lock path -> (its stat when written, document)

    @staticmethod
    def _signature(path: str) -> tuple[int, int] | None:
        try:
            st = os.stat(path)
        except FileNotFoundError:
            return None
        return st.st_mtime_ns, st.st_size

    def dump(self, dvcfile: Any, stages: list[Any]) -> None:
        """Write the entries of ``stages`` (of the ``dvc.yaml`` ``dvcfile``) into its lock file."""
        from dvc.stage import serialize
        from dvc.utils.serialize import dump_yaml, parse_yaml_for_update

        if not stages:
            return
        lock = dvcfile._lockfile  # noqa: SLF001 - DVC's own Lockfile of this dvc.yaml: its path and repository
        sig = self._signature(lock.path)
        kept = self._docs.get(lock.path)
        if kept is not None and kept[0] == sig:
            doc = kept[1]
        elif sig is None:
            doc = {}
        else:
            with open(lock.path, encoding="utf-8") as fh:
                doc = parse_yaml_for_update(fh.read(), lock.path)
        if not doc:
            doc.update({"schema": "2.0"})
        doc["stages"] = doc.get("stages", {})
        modified = False
        for stage in stages:
            entry = serialize.to_lockfile(stage)
            modified |= doc["stages"].get(stage.name, {}) != entry.get(stage.name, {})
            doc["stages"].update(entry)
        dump_yaml(lock.path, doc)
        self._docs[lock.path] = (self._signature(lock.path), doc)
        if modified:
            lock.repo.scm_context.track_file(lock.relpath)


class DvcProject:
    """The DVC side of a run, done in this process on one open repository: before a stage, what
    ``dvc repro`` does before its command (the stage as ``dvc.yaml`` resolves it, its outputs
    removed); after it, what ``dvc repro`` does after (as ``dvc commit --force``: the hashes of its
    deps, params and outs, its outs into the cache and the run-cache, its entry in ``dvc.lock``).

    Why not a ``dvc repro`` process per stage (DVC's documented way to run stages side by side): it
    spent about 3 s of every stage starting, reading the DAG and rewriting ``dvc.lock`` (7,700 lines,
    rewritten in ruamel's pure-Python round trip: 2 s a write), and waited for the repository lock.
    Here the DAG is read once, and the entries of the stages committed meanwhile go into ``dvc.lock``
    together, at most every ``write_every_s`` and at the end of the run (:meth:`close`); a run
    killed in between loses the entries of up to that many seconds of stages, which the next run
    then reruns.  Each write is DVC's (:class:`LockWriter`: the same entries, the same bytes) without
    parsing the file again: the document parsed at the first write is kept and updated."""

    def __init__(self, root: Path, write_every_s: float = 60.0) -> None:
        from dvc.repo import Repo

        self.root = Path(root)
        self.write_every_s = write_every_s
        self._repo = Repo(str(self.root))
        self._lock = threading.Lock()  # the open repository, one user at a time
        self._unwritten: list[Any] = []  # committed stages whose dvc.lock entries are not written yet
        self._written_at = time.monotonic()
        self._writer = LockWriter()

    def _stage(self, name: str) -> Any:
        found = [st for st in self._repo.index.stages if st.addressing == name]
        if len(found) != 1:
            raise KeyError(f"no stage '{name}' in the DAG")
        return found[0]

    def changed(self, name: str) -> bool:
        """Whether ``name``'s deps, params, outs or definition differ from its ``dvc.lock`` entry now (what
        ``dvc repro`` asks of each stage when it comes to it)."""
        with self._lock, self._repo.lock:
            return bool(self._stage(name).changed())

    def prepare(self, name: str) -> tuple[list[str], Path]:
        """Remove ``name``'s outputs (persistent ones are kept, as DVC keeps them); its command lines and folder."""
        with self._lock, self._repo.lock:
            stage = self._stage(name)
            stage.remove_outs(ignore_remove=False, force=False)
            cmd = stage.cmd if isinstance(stage.cmd, list) else [stage.cmd]
            return [str(c) for c in cmd], Path(stage.wdir)

    def commit(self, name: str) -> bool:
        """Record ``name``: its hashes, its outputs into the cache, and its ``dvc.lock`` entry now or with
        the next write (returned: whether ``dvc.lock`` was written).  A DVC error (an output missing) is raised."""
        with self._lock:
            with self._repo.lock:
                stage = self._stage(name)
                stage.save()
                stage.commit()
            self._unwritten = [st for st in self._unwritten if st.addressing != name] + [stage]
            if time.monotonic() - self._written_at < self.write_every_s:
                return False
            self._write()
            return True

    def close(self) -> None:
        """Write what is left and close the repository (its state database)."""
        with self._lock:
            self._write()
            self._repo.close()

    def _write(self) -> None:
        import logging

        log = logging.getLogger("dvc")  # its "Updating lock file" line: ddtp.repro says it in the stage's output
        level = log.level
        log.setLevel(logging.WARNING)
        try:
            by_file: dict[Any, list[Any]] = {}
            for stage in self._unwritten:
                by_file.setdefault(stage.dvcfile, []).append(stage)
            with self._repo.lock:
                for dvcfile, stages in by_file.items():
                    self._writer.dump(dvcfile, stages)
        finally:
            log.setLevel(level)
        self._unwritten = []
        self._written_at = time.monotonic()


class WarmStages:
    """The :class:`ddtp.stage_server.StageServer` for each stage width (its cores: the thread variables
    a cold start would get, :func:`run_pinned`), started when first needed, closed by :meth:`close`."""

    def __init__(self) -> None:
        self._servers: dict[int, Any] = {}
        self._lock = threading.Lock()
        self._scratch = Path(tempfile.mkdtemp(prefix="ddtp-stages-"))

    def run(self, cmd: str, cpus: tuple[int, ...], cwd: Path, env: Mapping[str, str]) -> tuple[int, str, float] | None:
        """``cmd`` in a warm child if it is ``python <script.py> [args]`` with the ``python`` on the PATH
        in this interpreter's folder (its virtual environment; else None: the caller runs it cold)."""
        from ddtp.stage_server import StageServer, python_script

        argv = python_script(cmd, cwd)
        found = shutil.which(cmd.split()[0]) if argv else None
        if argv is None or found is None or Path(found).parent.resolve() != Path(sys.executable).parent.resolve():
            return None
        with self._lock:
            server = self._servers.get(len(cpus))
            if server is None:
                server = self._servers[len(cpus)] = StageServer(len(cpus), self._scratch / str(len(cpus)))
        return server.run(argv, cpus, cwd, env, _RUNNING.add, _RUNNING.discard)

    def close(self) -> None:
        for server in self._servers.values():
            server.close()
        shutil.rmtree(self._scratch, ignore_errors=True)


def dvc_runner(
    project: DvcProject, force: bool = False, warm: WarmStages | None = None
) -> Callable[[str, tuple[int, ...]], tuple[int, str, float]]:
    """``run(name, cpus)``: stage ``name`` as ``dvc repro --single-item [--force] <name>`` runs it, on the
    cores ``cpus`` (:func:`run_pinned`): without ``force`` not at all if nothing it reads changed (a stage
    after one that ran but wrote the same bytes, as after a refactor), else its outputs removed, each line
    of its command in its folder under ``$SHELL`` (``/bin/sh`` without) with ``DVC_ROOT`` and
    ``DVC_STAGE`` set, and on success committed (:class:`DvcProject`).  With ``warm``, a command
    ``python <script.py> [args]`` is forked from a warm interpreter instead (:class:`WarmStages`: the
    same script, arguments, folder, cores and environment, without its ~4 s of imports)."""
    shell = os.environ.get("SHELL") or "/bin/sh"

    def run(name: str, cpus: tuple[int, ...]) -> tuple[int, str, float]:
        if not force and not project.changed(name):
            return 0, f"Stage '{name}' didn't change, skipping\n", 0.0
        cmds, wdir = project.prepare(name)
        env = {"DVC_ROOT": str(project.root.resolve()), "DVC_STAGE": name}
        output, cpu_s = [f"Running stage '{name}':\n"], 0.0
        for cmd in cmds:
            output.append(f"> {cmd}\n")
            res = warm.run(cmd, cpus, wdir, env) if warm is not None else None
            rc, out, cpu = res if res is not None else run_pinned([shell, "-c", cmd], cpus, wdir, env)
            output.append(out)
            cpu_s += cpu
            if rc != 0:
                output.append(f"ERROR: failed to reproduce '{name}': failed to run: {cmd}, exited with {rc}\n")
                return rc, "".join(output), cpu_s
        from dvc.exceptions import DvcException

        try:
            written = project.commit(name)
        except DvcException as exc:  # a missing output, as dvc repro reports it: the stage failed
            output.append(f"ERROR: failed to reproduce '{name}': {exc}\n")
            return 1, "".join(output), cpu_s
        output.append("Updating lock file 'dvc.lock'\n" if written else "Committed (its dvc.lock entry: next write)\n")
        return 0, "".join(output), cpu_s

    return run


def repro(
    root: Path,
    targets: Iterable[str] = (),
    force: bool = False,
    jobs: int = 0,
    timed_alone: bool = True,
    weights: Mapping[str, float] | None = None,
    wide: Iterable[str] = (),
    echo: Callable[[str], None] = print,
    warm: bool = True,
) -> RunReport:
    """Reproduce the DVC pipeline at ``root`` (or only ``targets`` and what they depend on) with
    up to ``jobs`` stages at once (0: one per core).  The stages that run are the changed ones and
    everything downstream of them (every stage with ``force``); with ``warm``, their Python commands
    forked from warm interpreters (:class:`WarmStages`)."""
    root = Path(root)
    dag = dvc_stages(root)
    scope = upstream_closure(dag, targets) if targets else set(dag)
    todo = scope if force else downstream_closure(dag, dvc_changed(root)) & scope
    stages = {n: dag[n] for n in todo}
    cpus = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else list(range(cores()))
    jobs = jobs or len(cpus)
    if not stages:
        echo("Data and pipelines are up to date.")
        return RunReport()
    echo(
        f"ddtp.repro: {len(stages)} stage(s) to run, up to {jobs} at once"
        + ("" if timed_alone else " (timed stages too)")
    )

    def started(name: str, mine: tuple[int, ...]) -> None:
        echo(f"ddtp.repro: started {name} on core{'s' if len(mine) > 1 else ''} {','.join(map(str, mine))}")

    def ended(name: str, o: Outcome) -> None:
        echo(o.output.rstrip("\n"))
        echo(
            f"ddtp.repro: {name} {'done' if o.returncode == 0 else f'FAILED (exit code {o.returncode})'} "
            f"in {o.wall_s:.1f} s\n"
        )

    project = DvcProject(root)
    servers = WarmStages() if warm else None
    try:
        runner = dvc_runner(project, force, servers)
        report = run_dag(stages, runner, cpus, jobs, weights, timed_alone, wide, started, ended)
    except BaseException:  # Ctrl-C or SIGTERM: the running stages' commands and their workers end too
        stop_running()
        raise
    finally:
        project.close()  # the lock entries written also after a failure or Ctrl-C: what ran stays recorded
        if servers is not None:
            servers.close()
    m, s = divmod(report.total_s, 60.0)
    echo(
        f"ddtp.repro: {len(report.outcomes)} stage(s) in {int(m)} min {s:.0f} s, up to {report.max_parallel} at once"
        + (f"; {report.failed} failed, {len(stages) - len(report.outcomes)} not started" if report.failed else "")
    )
    return report


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m ddtp.repro", description=__doc__.splitlines()[0])
    ap.add_argument("targets", nargs="*", help="stages to reproduce, with what they depend on (default: all)")
    ap.add_argument("-f", "--force", action="store_true", help="run every stage, changed or not (dvc repro --force)")
    ap.add_argument("-j", "--jobs", type=int, default=0, help="stages at once (default 0: one per core)")
    ap.add_argument(
        "--all-parallel",
        action="store_true",
        help="run the timed stages beside others too (their reported timings are then not their own)",
    )
    ap.add_argument(
        "--cold",
        action="store_true",
        help="start every stage command as a new process (default: Python stages forked from a warm interpreter)",
    )
    args = ap.parse_args(argv)
    root = Path.cwd()
    weights, wide = timing_hints(root)
    from dvc.exceptions import DvcException

    try:
        report = repro(
            root, args.targets, args.force, args.jobs, not args.all_parallel, weights, wide, warm=not args.cold
        )
    except (KeyError, ValueError, DvcException, RuntimeError) as exc:  # a bad target, -j or dvc.yaml: nothing ran
        print(f"error: {str(exc.args[0] if isinstance(exc, KeyError) else exc).splitlines()[0]}", file=sys.stderr)
        return 2
    return 1 if report.failed else 0


def _interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


if __name__ == "__main__":
    os.environ.setdefault("MLFLOW_DISABLE_TELEMETRY", "true")
    signal.signal(signal.SIGTERM, _interrupt)  # `kill` stops it as Ctrl-C does: stages ended, lock written
    sys.exit(main())
