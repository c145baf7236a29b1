"""Shared fixtures. Tests run from the repository root against the source tree."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))
# ... and so do the processes the tests start (nodes, the CLI): the venv's console scripts
# import the package from here, not the copy `pip install .` put in site-packages, which
# is stale the moment the tree changes (a test would pass or fail on yesterday's code).
# A test of an installed layout sets PYTHONPATH itself (test_package).
if str(REPO) not in os.environ.get("PYTHONPATH", "").split(os.pathsep):
    os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO), os.environ.get("PYTHONPATH", "")) if p)

from iiwa_rl_policy.threads import one_thread_default  # noqa: E402

# one intra-op thread in the tests and every process they start, as the CLI and the trainer use
# (before torch loads)
one_thread_default()

import iiwa_rl_sim  # noqa: E402,F401  (registers IiwaReach-v0)
from iiwa_rl_sim.env import IiwaReachEnv  # noqa: E402


@pytest.fixture
def env():
    e = IiwaReachEnv()
    yield e
    e.close()


@pytest.fixture
def bin_dir() -> Path:
    """Folder of this interpreter's console scripts (the venv's bin/)."""
    return Path(sys.executable).parent


@pytest.fixture
def subprocess_env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    return env


@pytest.fixture
def domain_id() -> int:
    """A fresh DDS domain per test (loopback-only profile, see iiwa_rl_sim.ros.dds)."""
    from iiwa_rl_sim.ros import dds

    domain = dds.fresh_domain_id()  # reserved on this host: parallel test runs never share it
    yield domain
    dds.release_domain_id(domain)


@pytest.fixture
def stack(domain_id, tmp_path):
    """Start node processes with ``stack.start(...)``; all are stopped after the test."""
    from rosutil import Stack

    s = Stack(domain_id, tmp_path)
    yield s
    s.stop_all()


@pytest.fixture
def probe(domain_id):
    from rosutil import Probe

    p = Probe(domain_id)
    yield p
    p.close()


def _made_once(tmp_path_factory, name: str, make) -> Path:
    """``make(path)`` run once per test session, whatever the number of xdist workers: the
    first worker to take the lock makes the file in the session's shared temp root, the
    others wait for it and use it."""
    import fcntl

    root = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        root = root.parent  # shared by the session's workers
    path = root / "shared" / name
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path.parent / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not path.exists():
            tmp = path.with_name(f"{name}.tmp{os.getpid()}{path.suffix}")
            make(tmp)
            os.replace(tmp, path)
    return path


@pytest.fixture(scope="session")
def tiny_model(tmp_path_factory) -> Path:
    """A small SB3 SAC ("MultiInputPolicy", IiwaReachEnv, [64, 64], 200 steps) saved to a zip."""

    def make(path: Path) -> None:
        from stable_baselines3 import SAC

        env = IiwaReachEnv()
        model = SAC("MultiInputPolicy", env, learning_starts=50, buffer_size=1000, batch_size=32,
                    policy_kwargs=dict(net_arch=[64, 64]), seed=0, device="cpu")
        model.learn(200)
        model.save(path)
        env.close()

    shared = _made_once(tmp_path_factory, "tiny_sac.zip", make)
    path = tmp_path_factory.mktemp("model") / "tiny_sac.zip"  # each worker its own copy (tests write beside it)
    path.write_bytes(shared.read_bytes())
    return path


@pytest.fixture(scope="session")
def zip_bomb(tmp_path_factory) -> Path:
    """A ~4.7 MB zip whose ``policy.pth`` inflates to 1 GiB of zeros (see zipbombs.py)."""
    from zipbombs import make_zip_bomb

    return _made_once(tmp_path_factory, "bomb.zip", make_zip_bomb)


# ---------------------------------------------------------------------- the quick tier
#: Modules of pure tests (no node, no DDS, no child process, no training): their tests form
#: the quick tier (``pytest -m quick``, the edit loop's ≤ 60 s), except any marked ``slow``
#: or using a fixture that starts processes or builds a model.
QUICK_MODULES = frozenset({
    "test_action_grid", "test_actor", "test_actuation", "test_architecture", "test_bag", "test_docs", "test_env",
    "test_evaluation", "test_her", "test_launcher", "test_params", "test_perturbations", "test_run_stats",
    "test_scheduler", "test_sim_core", "test_simulator", "test_study_report", "test_viewer",
})
PROCESS_FIXTURES = frozenset({"stack", "probe", "domain_id", "bin_dir", "subprocess_env", "tiny_model", "stack_bag"})


#: Tests that share a resource beyond a DDS domain run on one xdist worker, one at a time
#: (``--dist loadgroup``): the Ray clusters (each a head and workers of its own, heavy to start).
SERIAL_GROUPS = {"ray": lambda item: "ray" in item.name}


def pytest_collection_modifyitems(config, items):
    quick = pytest.mark.quick
    for item in items:
        for group, member in SERIAL_GROUPS.items():
            if member(item):
                item.add_marker(pytest.mark.xdist_group(group))
        module = item.module.__name__.rsplit(".", 1)[-1] if item.module is not None else ""
        if module in QUICK_MODULES and item.get_closest_marker("slow") is None \
                and not PROCESS_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(quick)


# ---------------------------------------------------------------------- wall-clock tests alone
@pytest.fixture(autouse=True)
def _timing_tests_run_alone(request, tmp_path_factory):
    """On xdist workers a ``timing`` test runs while no other test of the session does (its
    bounds are sized for load 4 on 2 cores, not for three other workers' node processes beside
    it): every test holds a shared lock while it runs, a timing test the exclusive one. A
    turnstile, held by a timing test while it waits for the running tests to end, keeps new
    ones from starting meanwhile (flock alone would let shared holders starve it)."""
    if not os.environ.get("PYTEST_XDIST_WORKER"):
        yield
        return
    import fcntl

    root = tmp_path_factory.getbasetemp().parent  # shared by the session's workers
    timing = request.node.get_closest_marker("timing") is not None
    with open(root / "timing.turnstile", "a") as gate, open(root / "timing.lock", "a") as lock:
        fcntl.flock(gate, fcntl.LOCK_EX)
        try:
            fcntl.flock(lock, fcntl.LOCK_EX if timing else fcntl.LOCK_SH)
        finally:
            fcntl.flock(gate, fcntl.LOCK_UN)
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)
