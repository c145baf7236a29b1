"""The layers of docs/architecture.md ("Layers"), as the import contracts of ``.importlinter``.

``lint-imports`` runs in a directory and analyses the packages found there (it puts the
working directory first on ``sys.path``), so the first test checks this source tree and
the second a copy of it with violations planted, which must be caught: the contracts
cannot pass vacuously (a contract naming a module that does not exist, or a linter
reading the installed copy instead of the tree, would fail here).
"""

import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("iiwa_rl_sim", "iiwa_rl_curriculum", "iiwa_rl_policy")

#: (file in the copy, line appended, the contract it must break)
PLANTED = [
    ("iiwa_rl_sim/sim_node.py", "from iiwa_rl_policy.policy_node import PolicyNode  # noqa", "packages"),
    ("iiwa_rl_curriculum/curriculum_node.py", "from iiwa_rl_sim.simulator import IiwaSimulator  # noqa",
     "curriculum-no-simulator"),
    ("iiwa_rl_policy/actor.py", "from iiwa_rl_policy.training.config import TrainConfig  # noqa", "policy-core"),
    ("iiwa_rl_policy/training/callbacks.py", "from iiwa_rl_policy.training import trainer  # noqa",
     "training-layers"),
    ("iiwa_rl_policy/bag/writer.py", "import rclpy  # noqa", "pure-core"),
]


def _lint(cwd: Path, *contracts: str) -> subprocess.CompletedProcess:
    lint = Path(sys.executable).with_name("lint-imports")
    # a missing linter fails (a skip would switch the contracts off unnoticed)
    assert lint.exists(), f"{lint} not found: install the test extra (bash scripts/setup.sh, or pip install import-linter==2.17)"
    args = [str(lint), "--no-cache", *(a for c in contracts for a in ("--contract", c))]
    return subprocess.run(args, cwd=cwd, capture_output=True, text=True, timeout=300)


def test_the_import_contracts_hold():
    out = _lint(ROOT)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "0 broken" in out.stdout and "BROKEN" not in out.stdout


def _copy_tree(dst: Path) -> None:
    for pkg in PACKAGES:
        shutil.copytree(ROOT / pkg, dst / pkg, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    shutil.copy(ROOT / ".importlinter", dst / ".importlinter")


def test_the_linter_catches_planted_violations(tmp_path):
    _copy_tree(tmp_path)
    ids = [contract for _, _, contract in PLANTED]
    clean = _lint(tmp_path, *ids)
    assert clean.returncode == 0, clean.stdout + clean.stderr  # the copy alone is clean
    for path, line, _ in PLANTED:
        with open(tmp_path / path, "a") as f:
            f.write(f"\n{line}\n")
    out = _lint(tmp_path, *ids)
    assert out.returncode == 1, out.stdout + out.stderr
    assert f"Contracts: 0 kept, {len(ids)} broken." in out.stdout, out.stdout
    report = out.stdout.split("Broken contracts")[1]
    # each planted import is named in the report, with the module that made it
    for path, line, _ in PLANTED:
        importer = path.removesuffix(".py").replace("/", ".")
        assert importer in report, f"{importer} ({line}) not reported:\n{report}"


def test_the_linter_catches_indirect_violations_through_a_third_module(tmp_path):
    """The "never" contracts hold through every path, not only direct imports: a simulator
    import planted in a module the curriculum node uses (the command gate), and a kinematics
    that reaches the simulator through the lock-step module, are both reported with their chain."""
    _copy_tree(tmp_path)
    contracts = ("curriculum-no-simulator", "kinematics-pure")
    assert _lint(tmp_path, *contracts).returncode == 0
    with open(tmp_path / "iiwa_rl_sim" / "command_gate.py", "a") as f:
        f.write("\nfrom iiwa_rl_sim.simulator import IiwaSimulator  # noqa\n")
    with open(tmp_path / "iiwa_rl_sim" / "kinematics.py", "a") as f:
        f.write("\nimport iiwa_rl_sim.lockstep  # noqa\n")
    out = _lint(tmp_path, *contracts)
    assert out.returncode == 1, out.stdout + out.stderr
    assert "Contracts: 0 kept, 2 broken." in out.stdout, out.stdout
    report = " ".join(out.stdout.split("Broken contracts")[1].split())
    assert "iiwa_rl_curriculum.curriculum_node -> iiwa_rl_sim.command_gate" in report, report
    assert "iiwa_rl_sim.kinematics -> iiwa_rl_sim.lockstep" in report, report
