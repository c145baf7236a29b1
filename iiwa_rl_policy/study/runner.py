"""A study: groups of training runs (algorithm × profile × seeds), run to completion
across interruptions, locally (K processes) or on Ray, then the robustness suite.

A study directory holds::

    study.yaml                          the study file it was started with
    <profile>/<algo>/seed<N>/           one run (see iiwa_rl_policy.training.trainer)
    <profile>/<algo>/seed<N>.log        its output
    robustness/<profile>/<algo>/seed<N>.json   the robustness suite on its best model
    ledger.json                         which runs were queued, started, resumed, reused, moved
                                        aside, and how each ended, each with its time (UTC)

Rules, per run (:func:`plan`):

* no directory → **start** it;
* a directory whose ``config.yaml`` equals the config the study asks for → **resume**
  it from its checkpoint, or **skip** it when it has finished (``final_model.zip`` and
  the last evaluation at the budget) — a finished run from an earlier revision is
  *reused* this way, and the ledger says which revision made it;
* a directory whose config differs (another revision's defaults, another budget) is
  never mixed in: it is **moved aside** to ``seed<N>.stale-<time>/`` (nothing is
  deleted) and the run starts afresh.

Every run is the SB3 path of ``iiwa-rl train`` in its own process with one torch thread
(``OMP/MKL/OPENBLAS_NUM_THREADS=1`` too). Pure Python, no rclpy.
"""

from __future__ import annotations

import copy
import fnmatch
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import yaml

from iiwa_rl_policy.fileio import atomic_write_json, read_json
from iiwa_rl_policy.training.config import ALGOS, TrainConfig, profile_path
from iiwa_rl_sim.config import ConfigError

LOCK = "study.lock"
LEDGER = "ledger.json"
THREAD_ENV = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}


class StudyError(ValueError):
    """A study file or directory is unusable; the message says why."""


# ---------------------------------------------------------------------- the study file
@dataclass(frozen=True)
class Group:
    """One arm of a study. ``variant`` (a short name) and ``overrides`` (TrainConfig keys, over
    the study's) make arms of one algorithm and profile that differ in a setting — a
    curriculum threshold, say; their runs live under ``<profile>/<algo>-<variant>/``."""

    name: str
    algo: str
    profile: str
    seeds: tuple[int, ...]
    variant: str = ""
    overrides: dict[str, Any] = field(default_factory=dict, hash=False)


@dataclass(frozen=True)
class Study:
    """A study file (``config/studies/*.yaml``)."""

    name: str
    steps: int
    groups: tuple[Group, ...]
    comparisons: tuple[tuple[str, str], ...] = ()
    robustness_groups: tuple[str, ...] = ()
    robustness_episodes: int = 100
    robustness_seed: int = 777
    overrides: dict[str, Any] = field(default_factory=dict)  # TrainConfig keys applied to every run

    @classmethod
    def load(cls, path: str | Path) -> "Study":
        path = Path(path)
        try:
            data = yaml.safe_load(path.read_text())
        except FileNotFoundError:
            raise StudyError(f"study file not found: {path}") from None
        except yaml.YAMLError as exc:
            raise StudyError(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from None
        if not isinstance(data, dict):
            raise StudyError(f"{path}: expected a mapping at the top level")
        return cls.from_dict(data, str(path))

    @classmethod
    def from_dict(cls, data: dict, where: str = "study") -> "Study":
        known = {"name", "steps", "groups", "comparisons", "robustness", "overrides"}
        unknown = sorted(set(data) - known)
        if unknown:
            raise StudyError(f"{where}: unknown key(s) {unknown}; valid: {sorted(known)}")
        steps = data.get("steps", 300_000)
        if not isinstance(steps, int) or isinstance(steps, bool) or steps < 1:
            raise StudyError(f"{where}: steps must be a whole number >= 1, got {steps!r}")
        groups = []
        for i, g in enumerate(data.get("groups") or []):
            if not isinstance(g, dict) or not {"name", "algo", "profile", "seeds"} <= set(g):
                raise StudyError(f"{where}: groups[{i}] needs name, algo, profile and seeds")
            extra = sorted(set(g) - {"name", "algo", "profile", "seeds", "variant", "overrides"})
            if extra:
                raise StudyError(f"{where}: groups[{i}]: unknown key(s) {extra}")
            variant, g_over = str(g.get("variant") or ""), g.get("overrides") or {}
            if variant and not re.fullmatch(r"[A-Za-z0-9_.]+", variant):
                raise StudyError(f"{where}: groups[{i}].variant must be letters, digits, '_' or '.', got {variant!r}")
            if not isinstance(g_over, dict) or (g_over and not variant):
                raise StudyError(f"{where}: groups[{i}].overrides must be a mapping, and needs a variant name")
            if g["algo"] not in ALGOS:
                raise StudyError(f"{where}: groups[{i}].algo must be one of {ALGOS}, got {g['algo']!r}")
            seeds = g["seeds"]
            if not isinstance(seeds, list) or not seeds or not all(isinstance(s, int) and s >= 0 for s in seeds):
                raise StudyError(f"{where}: groups[{i}].seeds must be a list of whole numbers >= 0")
            groups.append(Group(str(g["name"]), g["algo"], str(g["profile"]), tuple(seeds), variant, dict(g_over)))
        if not groups:
            raise StudyError(f"{where}: no groups")
        names = [g.name for g in groups]
        if len(set(names)) != len(names):
            raise StudyError(f"{where}: group names must be unique")
        runs = [(g.profile, g.algo, g.variant, s) for g in groups for s in g.seeds]
        if len(set(runs)) != len(runs):
            raise StudyError(f"{where}: a (profile, algo, variant, seed) run appears twice")
        comps = []
        for c in data.get("comparisons") or []:
            if not (isinstance(c, list) and len(c) == 2 and all(x in names for x in c)):
                raise StudyError(f"{where}: each comparison must be [group, group] of {names}, got {c!r}")
            comps.append((c[0], c[1]))
        rob = data.get("robustness") or {}
        rob_groups = tuple(rob.get("groups", []))
        for g in rob_groups:
            if g not in names:
                raise StudyError(f"{where}: robustness group {g!r} is not a group ({names})")
        episodes, seed = rob.get("episodes", 100), rob.get("seed", 777)
        if not isinstance(episodes, int) or episodes < 1 or not isinstance(seed, int) or seed < 0:
            raise StudyError(f"{where}: robustness.episodes must be >= 1 and robustness.seed >= 0")
        overrides = data.get("overrides") or {}
        if not isinstance(overrides, dict):
            raise StudyError(f"{where}: overrides must be a mapping of TrainConfig keys")
        study = cls(str(data.get("name", "study")), steps, tuple(groups), tuple(comps), rob_groups, episodes, seed,
                    dict(overrides))
        for run in study.runs():  # every profile exists and every override is valid
            run.config()
        return study

    def trains_like(self, other: "Study") -> bool:
        """Same runs (name, budget, groups, overrides): only what is done with finished
        runs (comparisons, robustness) may differ."""
        return (self.name, self.steps, self.groups, self.overrides) == (other.name, other.steps, other.groups,
                                                                          other.overrides)

    def runs(self) -> list["RunSpec"]:
        return [spec_of(g, s, self.steps, self.overrides) for g in self.groups for s in g.seeds]

    def group(self, name: str) -> Group:
        return next(g for g in self.groups if g.name == name)


@dataclass(frozen=True)
class RunSpec:
    group: str
    algo: str
    profile: str
    seed: int
    steps: int
    overrides: dict[str, Any] = field(default_factory=dict, hash=False, compare=False)
    variant: str = ""

    @property
    def slug(self) -> str:
        """The run's folder under its profile: the algorithm, and ``-<variant>`` if any."""
        return f"{self.algo}-{self.variant}" if self.variant else self.algo

    @property
    def key(self) -> str:
        return f"{self.profile}/{self.slug}/seed{self.seed}"

    def dir(self, root: Path) -> Path:
        return Path(root) / self.profile / self.slug / f"seed{self.seed}"

    def config(self) -> TrainConfig:
        """The TrainConfig this run must have: the profile's file, this algo, seed and budget."""
        try:
            path = profile_path(self.profile)
            cfg = TrainConfig.load(path, algo=self.algo, seed=self.seed, steps=self.steps)
            if self.overrides:
                data = cfg.to_dict()
                _deep_update(data, self.overrides)
                cfg = TrainConfig.from_dict(data)
        except ConfigError as exc:
            raise StudyError(f"run {self.key}: {exc}") from exc
        return cfg


def spec_of(group: Group, seed: int, steps: int, overrides: dict[str, Any] | None = None) -> RunSpec:
    """The run of ``group`` for ``seed``: the study's ``overrides`` with the group's over them."""
    merged = copy.deepcopy(overrides or {})
    _deep_update(merged, copy.deepcopy(group.overrides))
    return RunSpec(group.name, group.algo, group.profile, seed, steps, merged, group.variant)


def _deep_update(base: dict, changes: dict) -> None:
    for k, v in changes.items():
        if isinstance(v, dict) and isinstance(base.get(k), dict):
            _deep_update(base[k], v)
        else:
            base[k] = v


# ---------------------------------------------------------------------- run state
@dataclass
class RunStatus:
    spec: RunSpec
    state: str  # done | running | partial | left | stale
    step: int = 0
    stage: int | None = None
    wall_time_s: float | None = None
    eta_s: float | None = None
    revision: str | None = None
    note: str = ""


def _pid_alive(pid: int) -> bool:
    """A process that exists and is not a zombie (an exited child nobody reaped yet)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return True
    return state not in ("Z", "X")


def lock_owner(run_dir: Path) -> int | None:
    """PID of the live process training this run, or None: the study's lock file, else
    any process on this host whose command line trains into this directory (a run
    started by hand or by ``scripts/train_queue.sh`` is never started twice)."""
    return _lock_pid(run_dir / LOCK) or _training_pid(Path(run_dir))


def _lock_pid(lock: Path) -> int | None:
    """PID of the live process a lock file (JSON with ``pid``) names, or None."""
    pid = int((read_json(lock) or {}).get("pid", -1))
    return pid if pid > 0 and _pid_alive(pid) else None


def _training_pid(run_dir: Path) -> int | None:
    targets = {str(run_dir), str(run_dir.resolve())}
    for entry in Path("/proc").iterdir() if Path("/proc").is_dir() else ():
        if not entry.name.isdigit():
            continue
        try:
            argv = (entry / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        args = [a.decode(errors="replace") for a in argv]
        if "train" in args and "--out" in args:
            i = args.index("--out")
            if i + 1 < len(args):
                out = Path(args[i + 1])
                if not out.is_absolute():
                    try:
                        out = Path(os.readlink(entry / "cwd")) / out
                    except OSError:
                        continue
                if str(out) in targets or str(out.resolve()) in targets:
                    return int(entry.name)
    return None


def config_matches(run_dir: Path, expected: TrainConfig) -> bool:
    stored = run_dir / "config.yaml"
    if not stored.is_file():
        return False
    try:
        return TrainConfig.load(stored).to_dict() == expected.to_dict()
    except ConfigError:
        return False


def is_finished(run_dir: Path, steps: int) -> bool:
    """Its last evaluation is at the budget and a model is there (``final_model.zip``, or
    only ``best_model.zip`` for a run restored from the committed results, which keep the
    small files and the best model but not the final model)."""
    ev = read_json(run_dir / "evaluations.json")
    if not ev or not ((run_dir / "final_model.zip").is_file() or (run_dir / "best_model.zip").is_file()):
        return False
    evs = ev.get("evaluations") or []
    return bool(evs) and int(evs[-1]["step"]) >= steps


def status(spec: RunSpec, root: Path) -> RunStatus:
    d = spec.dir(root)
    info = read_json(d / "run_info.json") or {}
    st = RunStatus(spec, "left", revision=info.get("git_revision"))
    if not d.exists():
        return st
    if not config_matches(d, spec.config()):
        st.state, st.note = "stale", "config differs from the study's: moved aside when the study runs"
        return st
    ev = read_json(d / "evaluations.json") or {}
    evs = ev.get("evaluations") or []
    ckpt = read_json(d / "checkpoint" / "state.json") or read_json(d / "checkpoint.old" / "state.json") or {}
    st.step = max(int(evs[-1]["step"]) if evs else 0, int(ckpt.get("num_timesteps", 0)))
    st.stage = evs[-1].get("stage") if evs else None
    st.wall_time_s = ev.get("wall_time_s")
    if is_finished(d, spec.steps):
        st.state, st.step = "done", spec.steps
        return st
    st.state = "running" if lock_owner(d) else ("partial" if st.step else "left")
    if evs and evs[-1].get("steps_per_s"):  # the trainer's own wall-clock throughput
        st.eta_s = (spec.steps - st.step) / float(evs[-1]["steps_per_s"])
    elif st.wall_time_s and st.step:  # runs of earlier revisions: training time only
        st.eta_s = (spec.steps - st.step) * st.wall_time_s / st.step
    return st


# ---------------------------------------------------------------------- planning
def plan(study: Study, root: Path) -> list[tuple[RunSpec, str]]:
    """(run, action) with action in start | resume | skip | running | restart (stale)."""
    out = []
    for spec in study.runs():
        d = spec.dir(root)
        if not d.exists():
            out.append((spec, "start"))
        elif lock_owner(d):
            out.append((spec, "running"))
        elif not config_matches(d, spec.config()):
            out.append((spec, "restart"))
        elif is_finished(d, spec.steps):
            out.append((spec, "skip"))
        elif (d / "checkpoint" / "state.json").is_file() or (d / "checkpoint.old" / "state.json").is_file():
            out.append((spec, "resume"))
        else:
            out.append((spec, "restart"))  # started but no checkpoint yet: nothing to keep
    return out


def move_aside(run_dir: Path) -> Path:
    stamp = time.strftime("%Y%m%dT%H%M%S")
    dest = run_dir.with_name(f"{run_dir.name}.stale-{stamp}")
    os.replace(run_dir, dest)
    log = run_dir.with_name(run_dir.name + ".log")
    if log.exists():
        os.replace(log, dest.with_name(dest.name + ".log"))
    return dest


def train_command(spec: RunSpec, root: Path, resume: bool, cli: list[str] | None = None) -> list[str]:
    """argv of one run: ``iiwa-rl train`` (``cli``: another install's, e.g. a snapshot)."""
    base = list(cli) if cli else [sys.executable, "-m", "iiwa_rl_policy"]
    out = str(spec.dir(root))
    if resume:
        return [*base, "train", "--resume", "--out", out, "--no-progress"]
    # the exact config the study asks for (profile + algo + seed + budget + overrides)
    cfg_file = Path(root) / "configs" / f"{spec.profile}-{spec.slug}-seed{spec.seed}.yaml"
    cfg_file.parent.mkdir(parents=True, exist_ok=True)
    spec.config().save(cfg_file)
    return [*base, "train", "--config", str(cfg_file), "--out", out, "--no-progress"]


def _die_with_parent() -> None:  # pragma: no cover - runs in the child between fork and exec
    """The trainer gets SIGKILL when the process that started it dies (Linux prctl
    PR_SET_PDEATHSIG): a Ray worker lost with its node takes its run down with it, so the
    retry elsewhere never trains beside an orphan; the run resumes from its checkpoint."""
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)
    except (OSError, AttributeError):
        pass


class NodeLost(RuntimeError):
    """The Ray node this task ran on is gone (its raylet died): the run was stopped here."""


def run_training(argv: list[str], run_dir: str, log: str, root: str | None = None, key: str | None = None,
                 where: str | None = None, lost: Callable[[], bool] | None = None) -> int:
    """Run one training process with one thread, holding the run's lock file; returns
    its exit status. Used by the local pool and as the Ray task body.

    Safe to run again for the same run (a Ray task retried after its node was lost): it
    waits for a live trainer of the run to end, then trains from the run's checkpoint if it
    has one (``--resume``, whatever ``argv`` said) and, given ``root`` and ``key``, says so in
    the ledger (with ``where``, the node). ``lost()`` (polled every second) says the node is
    gone: the trainer is killed and :class:`NodeLost` raised, so nothing trains on where the
    cluster no longer looks."""
    run_dir_p = Path(run_dir)
    run_dir_p.mkdir(parents=True, exist_ok=True)
    while (pid := _lock_pid(run_dir_p / LOCK)) is not None and pid != os.getpid():
        time.sleep(1.0)  # another trainer of this run (an earlier attempt) has not ended yet
    has_checkpoint = any((run_dir_p / d / "state.json").is_file() for d in ("checkpoint", "checkpoint.old"))
    if has_checkpoint and "--resume" not in argv:
        argv = [*argv[: argv.index("train") + 1], "--resume", "--out", str(run_dir_p), "--no-progress"]
        if root is not None and key is not None:
            _ledger_add(Path(root), {"run": key, "action": "resume (the earlier attempt was lost)",
                                     **({"where": where} if where else {})})
    elif root is not None and key is not None and where:
        _ledger_add(Path(root), {"run": key, "action": "running", "where": where})
    env = {**os.environ, **THREAD_ENV}
    with open(log, "ab") as f:
        proc = subprocess.Popen(argv, stdout=f, stderr=subprocess.STDOUT, env=env, start_new_session=True,
                                preexec_fn=_die_with_parent)
        (run_dir_p / LOCK).write_text(json.dumps({"pid": proc.pid, "host": os.uname().nodename,
                                                  "started": time.time(), **({"where": where} if where else {})}))
        try:
            while True:
                try:
                    return proc.wait(timeout=1.0)
                except subprocess.TimeoutExpired:
                    if lost is not None and lost():
                        os.killpg(proc.pid, signal.SIGKILL)
                        proc.wait()
                        raise NodeLost(f"{run_dir}: the node was lost; the run stopped at its last checkpoint")
        except NodeLost:
            raise
        except BaseException:
            proc.send_signal(signal.SIGINT)  # the trainer keeps its last checkpoint
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
            raise
        finally:
            try:
                (run_dir_p / LOCK).unlink()
            except FileNotFoundError:
                pass


# ---------------------------------------------------------------------- ledger
def _ledger_add(root: Path, entry: dict) -> None:
    """Append one entry; an exclusive lock (``ledger.json.lock``) makes the read-modify-write
    whole when the runner and its tasks (Ray workers, other processes) write at once."""
    import fcntl

    path = Path(root) / LEDGER
    with open(path.with_name(path.name + ".lock"), "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        data = read_json(path) or {"entries": []}
        data["entries"].append({"time": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), **entry})
        atomic_write_json(path, data, per_process=True)


def current_revision() -> str | None:
    from iiwa_rl_sim.paths import repo_root

    root = repo_root() or Path.cwd()
    try:
        return subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True,
                              timeout=10).stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        return None


# ---------------------------------------------------------------------- backends
class LocalBackend:
    """K runs at once as child processes of this one. Runs of the study that another
    process is training (``busy``: their directories) hold a slot until they end, so the
    machine never runs more than K."""

    def __init__(self, jobs: int, busy: list[Path] | None = None, poll_s: float = 30.0) -> None:
        self.jobs = int(jobs)
        self.busy = list(busy or [])
        self.poll_s = float(poll_s)

    def run_all(self, tasks: list[tuple[RunSpec, list[str], Path, Path]], report: Callable[[str], None],
                on_start: Callable[[RunSpec], None] = lambda spec: None,
                on_exit: Callable[[RunSpec, int], None] = lambda spec, rc: None) -> dict[str, int]:
        """Runs ``tasks``; ``on_start``/``on_exit`` are called (in this thread) as each run
        is launched and as it ends, so a record survives a runner killed half-way."""
        results: dict[str, int] = {}
        with ThreadPoolExecutor(max_workers=self.jobs) as pool:
            pending: dict[Future, RunSpec] = {}
            queue = list(tasks)
            while queue or pending:
                self.busy = [d for d in self.busy if lock_owner(d)]
                while queue and len(pending) + len(self.busy) < self.jobs:
                    spec, argv, run_dir, log = queue.pop(0)
                    report(f"started  {spec.key}")
                    on_start(spec)
                    pending[pool.submit(run_training, argv, str(run_dir), str(log))] = spec
                if not pending:
                    time.sleep(self.poll_s)  # only runs of another process hold the slots
                    continue
                done, _ = wait(pending, timeout=self.poll_s if self.busy else None, return_when=FIRST_COMPLETED)
                for fut in done:
                    spec = pending.pop(fut)
                    results[spec.key] = fut.result()
                    report(f"finished {spec.key} (exit {results[spec.key]})")
                    on_exit(spec, results[spec.key])
        return results


def is_loopback(address: str | None) -> bool:
    """A Ray address on this host's loopback (``127.x.y.z:port``, ``localhost:port``), or None."""
    if not address:
        return True
    host = address.rsplit(":", 1)[0].strip("[]")
    return host == "localhost" or host.startswith("127.") or host == "::1"


def _single_host_ray(ray) -> None:
    """Keep Ray on 127.0.0.1. Ray replaces 127.0.0.1 / localhost — in an address to connect
    to and as a node's IP — by the machine's outward IP unless it runs in its single-host
    mode (``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0``, read at import; measured with Ray 2.61: a
    local ``ray.init`` then binds its raylet to 127.0.0.1, and a driver reaches a cluster whose
    nodes were started on 127.0.0.1). Set for this process and the workers it starts."""
    os.environ["RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"] = "0"
    from ray._private import ray_constants

    ray_constants.ENABLE_RAY_CLUSTER = False


class RayBackend:
    """Each run a Ray task (``num_cpus=1``, one thread); the study directory must be on a
    path every node shares. ``address=None`` starts a local Ray on 127.0.0.1; an address on
    127.0.0.1 joins a cluster of nodes on this host (scripts/ray_local_cluster.py), kept on
    loopback too; any other address is a cluster across machines (``ray start`` on each)."""

    def __init__(self, address: str | None, jobs: int) -> None:
        try:
            import ray
        except ImportError as exc:
            raise StudyError("--backend ray needs Ray: pip install '.[ray]'") from exc
        self.ray = ray
        if not ray.is_initialized():
            kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False}
            if is_loopback(address):
                _single_host_ray(ray)
            if address:
                kwargs["address"] = address
            else:
                tmp = Path("/tmp") / f"iiwa-rl-ray-{os.getpid()}"  # short: Ray's socket paths are length-limited
                kwargs.update(num_cpus=int(jobs), _temp_dir=str(tmp), _node_ip_address="127.0.0.1")
            ray.init(**kwargs, runtime_env={"env_vars": THREAD_ENV})

    def run_all(self, tasks, report, on_start=lambda spec: None, on_exit=lambda spec, rc: None) -> dict[str, int]:
        """As :meth:`LocalBackend.run_all`; a run counts as started when it is submitted
        (Ray decides when its task begins)."""
        # a task whose node is lost is retried on another (max_retries): run_training then
        # resumes the run from its checkpoint and the ledger says where
        remote = self.ray.remote(num_cpus=1, max_retries=3)(_ray_training)
        refs = {}
        for spec, argv, run_dir, log in tasks:
            report(f"submitted {spec.key}")
            on_start(spec)
            refs[remote.remote(argv, str(run_dir), str(log), str(Path(run_dir).parents[2]), spec.key)] = spec
        results = {}
        pending = list(refs)
        while pending:
            done, pending = self.ray.wait(pending, num_returns=1)
            for ref in done:
                spec = refs[ref]
                results[spec.key] = int(self.ray.get(ref))
                report(f"finished {spec.key} (exit {results[spec.key]})")
                on_exit(spec, results[spec.key])
        return results

    def close(self) -> None:
        self.ray.shutdown()


def _ray_training(argv: list[str], run_dir: str, log: str, root: str, key: str) -> int:
    """The Ray task: :func:`run_training`, naming the node it runs on in the ledger."""
    import ray

    node = ray.get_runtime_context().get_node_id()
    raylet = os.getppid()  # a Ray worker is its raylet's child: orphaned, the node is gone
    try:
        return run_training(argv, run_dir, log, root, key, where=f"ray node {node[:12]}",
                            lost=lambda: os.getppid() != raylet)
    except NodeLost:
        os._exit(1)  # as the node's other processes: the owner retries the task elsewhere


# ---------------------------------------------------------------------- the study
def run_study(study_path: Path, root: Path, jobs: int, backend: str = "local", address: str | None = None,
              cli: list[str] | None = None, report: Callable[[str], None] = print,
              only: list[str] | None = None) -> dict[str, Any]:
    """Plan, then run every run that is not finished; returns {key: action/exit}.
    ``only``: shell patterns on run keys (``paper/curriculum-sac-her/seed40*``); the other
    runs are left as they are ("not selected")."""
    study = Study.load(study_path)
    for pattern in only or []:
        if not any(fnmatch.fnmatchcase(r.key, pattern) for r in study.runs()):
            raise StudyError(f"--only {pattern!r} matches no run of the study (runs are named like "
                             f"{study.runs()[0].key})")
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    stored = root / "study.yaml"
    if stored.exists():
        before = Study.load(stored)
        if not before.trains_like(study):
            raise StudyError(f"{root} holds another study ({stored}); use another directory")
        if before != study:  # the same runs; new comparisons or robustness groups
            shutil.copyfile(study_path, stored)
            report(f"{stored}: comparisons or robustness changed (the runs did not); updated from {study_path}")
    else:
        shutil.copyfile(study_path, stored)
    revision = current_revision()
    tasks, summary, busy, resumed = [], {}, [], set()
    for spec, action in plan(study, root):
        d = spec.dir(root)
        if only and not any(fnmatch.fnmatchcase(spec.key, p) for p in only):
            summary[spec.key] = "not selected"
            continue
        summary[spec.key] = action
        if action == "running":
            report(f"running elsewhere (pid {lock_owner(d)}): {spec.key}")
            busy.append(d)
            continue
        if action == "skip":
            info = read_json(d / "run_info.json") or {}
            rev = info.get("git_revision")
            reused = rev is not None and revision is not None and not str(rev).startswith(revision)
            _ledger_add(root, {"run": spec.key, "action": "skip (finished)", "revision": rev, "reused": reused})
            report(f"finished already{' (reused from revision ' + str(rev) + ')' if reused else ''}: {spec.key}")
            continue
        if action == "restart" and d.exists():
            dest = move_aside(d)
            _ledger_add(root, {"run": spec.key, "action": "moved aside", "to": dest.name})
            report(f"config differs or nothing to resume: moved {d.name} aside to {dest.name}")
        resume = action == "resume"
        if resume:
            resumed.add(spec.key)
        _ledger_add(root, {"run": spec.key, "action": "queued (resume)" if resume else "queued (start)",
                           "revision": revision})
        d.parent.mkdir(parents=True, exist_ok=True)
        tasks.append((spec, train_command(spec, root, resume, cli), d, d.with_name(d.name + ".log")))
    if not tasks:
        return summary

    def on_start(spec: RunSpec) -> None:
        _ledger_add(root, {"run": spec.key, "action": "resume" if spec.key in resumed else "start",
                           "revision": revision})

    def on_exit(spec: RunSpec, rc: int) -> None:
        summary[spec.key] = f"exit {rc}"
        _ledger_add(root, {"run": spec.key, "action": f"exit {rc}"})

    if backend == "ray":
        be = RayBackend(address, jobs)
        try:
            be.run_all(tasks, report, on_start, on_exit)
        finally:
            be.close()
    elif backend == "local":
        LocalBackend(jobs, busy).run_all(tasks, report, on_start, on_exit)
    else:
        raise StudyError(f"backend must be 'local' or 'ray', got {backend!r}")
    return summary


def robustness_path(spec: RunSpec, root: Path) -> Path:
    return Path(root) / "robustness" / spec.profile / spec.slug / f"seed{spec.seed}.json"


def run_robustness(study: Study, root: Path, report: Callable[[str], None] = print,
                   conditions: list[str] | None = None) -> list[Path]:
    """The robustness suite on the best model of every finished run of the robustness
    groups (skipping results newer than their model); returns the files written. Runs in
    this process with one torch thread, as every training run does (a second thread only
    fights the run on the other core)."""
    import torch

    from iiwa_rl_policy.training.models import evaluation_policy
    from iiwa_rl_policy.study.robustness import robustness, select

    torch.set_num_threads(1)

    written = []
    for gname in study.robustness_groups:
        for spec in [r for r in study.runs() if r.group == gname]:
            d = spec.dir(root)
            model = d / "best_model.zip"
            out = robustness_path(spec, root)
            if not is_finished(d, spec.steps) or not model.is_file():
                report(f"robustness: {spec.key} not finished, skipped")
                continue
            if out.is_file() and out.stat().st_mtime >= model.stat().st_mtime:
                continue
            out.parent.mkdir(parents=True, exist_ok=True)
            lock = out.with_name(out.name + ".lock")
            owner = _claim(lock)
            if owner is not None:
                report(f"robustness: {spec.key} in flight in pid {owner}, skipped")
                continue
            try:
                policy, cfg = evaluation_policy(model)
                t0 = time.perf_counter()
                res = robustness(policy, cfg, select(conditions), study.robustness_episodes, study.robustness_seed)
                res = {"model": str(model), "run": spec.key, "group": gname, **res,
                       "wall_time_s": round(time.perf_counter() - t0, 1)}
                atomic_write_json(out, res)  # a reader never sees half a result
            finally:
                lock.unlink(missing_ok=True)
            written.append(out)
            report(f"robustness: {spec.key} -> {out}")
    return written


def _claim(lock: Path) -> int | None:
    """Take ``lock`` for this process (a hard link, atomic): None when taken, else the PID of the live
    process that holds it (two robustness processes on one study never score one model
    twice). A lock whose process is gone is taken over."""
    mine = lock.with_name(f"{lock.name}.{os.getpid()}")
    mine.write_text(json.dumps({"pid": os.getpid(), "host": os.uname().nodename}))
    try:
        for _ in range(2):
            try:
                os.link(mine, lock)  # atomic, fails if it exists: a lock is never seen empty
                return None
            except FileExistsError:
                pid = _lock_pid(lock)
                if pid is not None and pid != os.getpid():
                    return pid
                lock.unlink(missing_ok=True)  # stale: its process ended without removing it
        raise StudyError(f"cannot take {lock}: another process keeps replacing it")
    finally:
        mine.unlink(missing_ok=True)


__all__ = ["Group", "LocalBackend", "RayBackend", "RunSpec", "RunStatus", "Study", "StudyError", "plan",
           "run_robustness", "run_study", "status"]
