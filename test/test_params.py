"""Every node parameter and every numeric CLI option is checked against its table entry.

* the full tables, through the pure check (fast): for every declared parameter of every
  node, NaN, ±inf, negative, zero, out-of-range and wrong-type values, each where it is
  invalid for that parameter, are refused with one line naming the parameter and its range;
* real node processes for a subset (every kind of parameter of every node, and the values
  the issue's probes found): exit status 2 and one stderr line naming the parameter;
* at run time: a set_parameters call with a bad value is refused with that reason;
* ``iiwa-rl up/train/evaluate`` with bad numeric options: one line, exit status 2.
"""

from __future__ import annotations

import array
import math
import re
import subprocess
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
import yaml

from iiwa_rl_curriculum.episodes import CURRICULUM_NODE_PARAMS
from iiwa_rl_policy.policy_params import POLICY_NODE_PARAMS
from iiwa_rl_sim.params import KINDS, ParamError, ParamSpec, check_params, check_update
from iiwa_rl_sim.sim_params import SIM_NODE_PARAMS

REPO = Path(__file__).resolve().parents[1]
TABLES = {"sim": SIM_NODE_PARAMS, "policy": POLICY_NODE_PARAMS, "curriculum": CURRICULUM_NODE_PARAMS}
NAN, INF = float("nan"), float("inf")
ALL_SPECS = [(node, s) for node, specs in TABLES.items() for s in specs]


def _allowed(spec: ParamSpec, x) -> bool:
    """The oracle, from the interval text alone: is the number x inside it (or special)?"""
    if any(type(v) is type(x) and v == x for v, _ in spec.special):
        return True
    lo, hi, lo_open, hi_open = spec.bounds
    x = float(x)
    return math.isfinite(x) and (lo < x if lo_open else lo <= x) and (x < hi if hi_open else x <= hi)


def bad_values(spec: ParamSpec) -> list[tuple[str, object]]:
    """(what, value) that ``spec`` must refuse: NaN, +inf, -inf, negative, zero, beyond
    the range and the wrong type, each only where it is invalid for this parameter."""
    out: list[tuple[str, object]] = []
    if spec.kind in ("float", "int", "floats"):
        lo, hi, _, _ = spec.bounds
        num = float if spec.kind != "int" else int
        candidates = [("negative", num(-1)), ("negative", num(-7)), ("zero", num(0)),
                      ("below the range", num(lo) - num(1)), ("above the range", num(hi) + num(1))]
        numbers = [(w, v) for w, v in candidates if not _allowed(spec, v)]
        if spec.kind == "float":
            out += [("NaN", NAN), ("+inf", INF), ("-inf", -INF), *numbers,
                    ("wrong type: string", "abc"), ("wrong type: integer", 1), ("wrong type: bool", True)]
        elif spec.kind == "int":
            out += [*numbers, ("wrong type: string", "abc"), ("wrong type: float", 1.5), ("wrong type: NaN", NAN),
                    ("wrong type: bool", True)]
        else:
            n = spec.length or spec.per
            out += [(f"{w} element", array.array("d", [float(v)] * n)) for w, v in
                    [("NaN", NAN), ("+inf", INF), ("-inf", -INF), *numbers]]
            out += [("wrong length", array.array("d", [float(lo)] * (n + 1))), ("empty", array.array("d")),
                    ("wrong type: integers", array.array("q", [0] * n)), ("wrong type: string", "abc"),
                    ("wrong type: scalar", float(lo))]
    elif spec.kind == "bool":
        out += [("wrong type: string", "abc"), ("wrong type: integer", 1), ("wrong type: float", 0.0)]
    else:
        out += [("wrong type: integer", 5), ("wrong type: bool", True), ("wrong type: float", NAN)]
        if spec.choices:
            out += [("not a choice", "nope"), ("empty", "")]
        elif spec.pattern:
            out += [("not a match", "bad name!")]
            if re.fullmatch(spec.pattern, "") is None:
                out += [("empty", "")]
        elif spec.nonempty:
            out += [("empty", "")]
    return out


def test_every_kind_of_parameter_is_in_the_tables():
    assert {s.kind for _, s in ALL_SPECS} == set(KINDS)
    for node, specs in TABLES.items():
        names = [s.name for s in specs]
        assert len(names) == len(set(names)), node
        assert {"executor", "use_sim_time"} <= set(names), node


@pytest.mark.parametrize("node, spec", ALL_SPECS, ids=[f"{n}.{s.name}" for n, s in ALL_SPECS])
def test_every_parameter_refuses_bad_values_with_one_line(node, spec):
    spec.check(spec.default)  # the default is valid (raises otherwise)
    for value, _ in spec.special:
        assert spec.problem(value) is None
    if spec.kind in ("float", "int"):
        lo, hi, lo_open, hi_open = spec.bounds
        for edge, is_open in ((lo, lo_open), (hi, hi_open)):
            if not is_open:
                assert spec.problem(float(edge) if spec.kind == "float" else int(edge)) is None, edge
    cases = bad_values(spec)
    kinds_tested = {w.split(":")[0].split()[0] for w, _ in cases}
    if spec.kind == "float":
        assert {"NaN", "+inf", "-inf", "wrong"} <= kinds_tested
    for what, value in cases:
        with pytest.raises(ParamError) as err:
            check_params([spec], {spec.name: value})
        msg = str(err.value)
        assert "\n" not in msg, (what, msg)
        assert msg.startswith(f"parameter {spec.name} must be {spec.describe()}, got "), (what, msg)
        if spec.interval:
            assert spec.interval in msg and spec.unit in msg
        if what == "wrong type: integer" and spec.kind == "float":
            assert "write 1.0 for a floating-point parameter" in msg  # the hint applies here ...
        elif "; write " in msg:
            assert spec.kind in ("float", "floats") and "integer" in msg, msg  # ... and only where it applies
        # at run time the same check refuses the value, or says it is read-only
        reason = check_update(TABLES[node], [(spec.name, value)])
        assert reason is not None and spec.name in reason
        assert ("read-only" in reason) == spec.read_only


def test_runtime_parameters_are_few_and_the_rest_read_only():
    runtime = {node: sorted(s.name for s in specs if s.runtime and not s.builtin) for node, specs in TABLES.items()}
    assert runtime == {"sim": ["command_timeout", "seed"], "policy": ["input_timeout"],
                       "curriculum": ["reset_sim", "threshold"]}
    assert check_update(SIM_NODE_PARAMS, [("command_timeout", 0.2), ("seed", 7)]) is None
    assert "physics_hz is read-only" in check_update(SIM_NODE_PARAMS, [("seed", 7), ("physics_hz", 120.0)])


@pytest.mark.parametrize("node", sorted(TABLES))
def test_shipped_config_files_fit_the_tables(node):
    """Every key of config/<node>.yaml is a declared parameter and its value passes."""
    specs = {s.name: s for s in TABLES[node]}
    values = yaml.safe_load((REPO / "config" / f"{node}.yaml").read_text())[node]["ros__parameters"]
    unknown = sorted(set(values) - set(specs))
    assert not unknown, f"config/{node}.yaml sets undeclared parameters {unknown}"
    for name, value in values.items():
        if specs[name].kind == "floats":
            value = [float(x) for x in value]
        assert specs[name].problem(value) is None, (name, value)
    for spec in specs.values():  # and the table's defaults are the file's (rclpy's own aside)
        if spec.name in values and not spec.builtin:
            assert values[spec.name] == spec.default, spec.name


# ---------------------------------------------------------------------- real processes
#: (node, -p overrides as ROS reads them, the parameter the one line must name). Every kind
#: of parameter of every node, and the issue's probes (NaN torque, inf threshold, a
#: negative rate with and without the timer trigger, a string for an integer).
PROCESS_CASES = [
    ("sim", {"max_torque": ".nan"}, "max_torque"),
    ("sim", {"seed": "abc"}, "seed"),
    ("sim", {"max_catch_up": "0"}, "max_catch_up"),
    ("sim", {"gui": "5"}, "gui"),
    ("sim", {"mode": "fast"}, "mode"),
    ("sim", {"home_pose": "[.inf,0.0,0.0,0.0,0.0,0.0,0.0]"}, "home_pose"),
    ("sim", {"physics_hz": "240"}, "physics_hz"),
    ("policy", {"max_torque": ".nan"}, "max_torque"),
    ("policy", {"trigger": "timer", "rate": "-5.0"}, "rate"),
    ("policy", {"rate": "-5.0"}, "rate"),
    ("policy", {"decimation": "-4"}, "decimation"),
    ("policy", {"policy": "learned"}, "policy"),
    ("policy", {"input_timeout": "-.inf"}, "input_timeout"),
    ("policy", {"use_sim_time": "abc"}, "use_sim_time"),
    ("curriculum", {"distance_threshold": ".inf"}, "distance_threshold"),
    ("curriculum", {"window": "0"}, "window"),
    ("curriculum", {"seed": "abc"}, "seed"),
    ("curriculum", {"judge": "1.0"}, "judge"),
    ("curriculum", {"sim_reset_service": "'bad name'"}, "sim_reset_service"),
    ("curriculum", {"stage_half_extents": "[0.1,0.1,.nan]"}, "stage_half_extents"),
    ("curriculum", {"goal_center": "[0.6,0.0]"}, "goal_center"),
]


def test_process_cases_cover_every_kind_of_every_node():
    for node, specs in TABLES.items():
        by_name = {s.name: s for s in specs}
        covered = {by_name[name].kind for n, _, name in PROCESS_CASES if n == node}
        assert covered == {s.kind for s in specs}, node


def _start_and_wait(node: str, params: dict, domain_id: int) -> tuple[int, str, str]:
    from iiwa_rl_sim.ros import dds, launcher

    argv = launcher.node_command(node, params)
    proc = subprocess.Popen(argv, env=dds.child_environment(domain_id), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, stdin=subprocess.DEVNULL, text=True, start_new_session=True)
    try:
        out, err = proc.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
    return proc.returncode, out, err


def test_bad_parameters_exit_2_with_one_stderr_line(domain_id):
    """The subset above, as real node processes (four at a time: they exit while declaring)."""
    with ThreadPoolExecutor(max_workers=4) as pool:
        results = list(pool.map(lambda c: _start_and_wait(c[0], c[1], domain_id), PROCESS_CASES))
    for (node, params, name), (code, out, err) in zip(PROCESS_CASES, results):
        lines = err.strip().splitlines()
        assert code == 2 and len(lines) == 1, (node, params, code, out, err)
        spec = {s.name: s for s in TABLES[node]}[name]
        assert lines[0].startswith(f"{node}_node: error: parameter {name} must be"), lines[0]
        assert spec.describe() in lines[0] or spec.builtin, lines[0]
        if name == "physics_hz":
            assert "write 240.0" in lines[0]  # an integer given for a double: the hint applies
        elif name == "seed":
            assert "decimal point" not in lines[0]  # an integer parameter: it does not


def test_the_decimal_point_hint_only_where_it_applies():
    """run_node's text for a type error rclpy raised itself (a parameter it declares)."""
    from rclpy.exceptions import InvalidParameterTypeException
    from rclpy.parameter import Parameter

    from iiwa_rl_sim.ros.node import parameter_exception_text

    as_double = parameter_exception_text(InvalidParameterTypeException(Parameter("rate", value=240), "DOUBLE"))
    assert as_double.startswith("parameter rate must be of type double, got '240'") and "240.0" in as_double
    as_int = parameter_exception_text(InvalidParameterTypeException(Parameter("seed", value="abc"), "INTEGER"))
    assert as_int.startswith("parameter seed must be of type integer, got 'abc'") and "decimal" not in as_int


def _set(probe, node: str, name: str, value):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters

    if isinstance(value, bool):
        v = ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=value)
    elif isinstance(value, int):
        v = ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=value)
    else:
        v = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
    req = SetParameters.Request(parameters=[Parameter(name=name, value=v)])
    return probe.call(SetParameters, f"/{node}/set_parameters", req, timeout=60).results[0]


def test_runtime_set_parameters_refuses_bad_values_with_the_reason(stack, probe):
    stack.start("policy", {"policy": "scripted"})
    stack.start("curriculum", {"judge": False})
    for node, name, ok in (("policy", "input_timeout", 0.2), ("curriculum", "threshold", 0.9)):
        spec = {s.name: s for s in TABLES[node]}[name]
        for bad in (NAN, INF, -INF, -1.0, 0.0, 11.0 if node == "policy" else 1.5):
            res = _set(probe, node, name, bad)
            assert not res.successful and res.reason.startswith(f"parameter {name} must be {spec.describe()}"), res.reason
        wrong_type = _set(probe, node, name, 1)  # rclpy refuses the type before the callback
        assert not wrong_type.successful and "type" in wrong_type.reason.lower()
        assert _set(probe, node, name, ok).successful
    read_only = _set(probe, "policy", "max_torque", 100.0)
    assert not read_only.successful and "read-only" in read_only.reason
    assert _set(probe, "curriculum", "reset_sim", False).successful
    for proc in stack.procs.values():
        assert proc.poll() is None  # refusals never take a node down


# ---------------------------------------------------------------------- CLI
CLI_CASES = [
    (["up", "--episodes", "0"], "--episodes"),
    (["up", "--episodes", "nan"], "--episodes"),
    (["up", "--episodes", "-3"], "--episodes"),
    (["up", "--seed", "-1"], "--seed"),
    (["up", "--hold", "nan"], "--hold"),
    (["up", "--hold", "inf"], "--hold"),
    (["up", "--hold", "-1"], "--hold"),
    (["up", "--timeout", "0"], "--timeout"),
    (["up", "--timeout", "-inf"], "--timeout"),
    (["up", "--domain-id", "500"], "--domain-id"),
    (["up", "--stage", "4"], "--stage"),
    (["train", "--out", "unused", "--steps", "0"], "--steps"),
    (["train", "--out", "unused", "--steps", "inf"], "--steps"),
    (["train", "--out", "unused", "--seed", "-1"], "--seed"),
    (["train", "--out", "unused", "--seed", "4294967296"], "--seed"),
    (["evaluate", "m.zip", "--episodes", "0"], "--episodes"),
    (["evaluate", "m.zip", "--episodes", "1e3"], "--episodes"),
    (["evaluate", "m.zip", "--seed", "nan"], "--seed"),
    (["rollout", "--episodes", "-1"], "--episodes"),
]


@pytest.mark.parametrize("argv, option", CLI_CASES, ids=[" ".join(a) for a, _ in CLI_CASES])
def test_cli_bad_numeric_options_one_line_exit_2(argv, option, capsys):
    from iiwa_rl_policy.cli.main import main

    with pytest.raises(SystemExit) as exc:
        main(argv)
    err = capsys.readouterr().err
    assert exc.value.code == 2
    assert len(err.strip().splitlines()) == 1 and f"argument {option}" in err, err
    assert err.startswith(f"iiwa-rl {argv[0]}: error:") and "Traceback" not in err


def test_cli_process_exit_status_and_one_line(bin_dir):
    for argv in (["up", "--hold", "nan"], ["train", "--out", "x", "--seed", "-1"], ["evaluate", "m.zip", "--episodes", "0"]):
        out = subprocess.run([str(bin_dir / "iiwa-rl"), *argv], capture_output=True, text=True, timeout=120)
        assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1, out.stderr


def test_training_config_seed_and_steps_are_checked():
    from iiwa_rl_policy.training.config import TrainConfig
    from iiwa_rl_sim.config import ConfigError

    for bad in ({"seed": -1}, {"seed": 2**32}, {"seed": 1.5}, {"steps": float("inf")}, {"steps": "3e5"},
                {"penalty_ramp_steps": float("nan")}, {"sac": {"net_arch": [256, "x"]}}):
        with pytest.raises(ConfigError) as err:
            TrainConfig.from_dict(bad)
        assert "\n" not in str(err.value) and next(iter(bad)).split(".")[-1] in str(err.value)


# ---------------------------------------------------------------- TaskConfig <-> ROS parameters
def test_task_config_round_trips_through_ros_parameters():
    from iiwa_rl_sim.config import TaskConfig, params_from_task_config, task_config_from_params

    task = TaskConfig(goal_center=(0.5, -0.1, 0.6), stage_half_extents=((0.1, 0.1, 0.05), (0.2, 0.3, 0.1)),
                      distance_threshold=0.04, min_start_distance=0.0, max_episode_steps=250)
    params = params_from_task_config(task)
    assert params["stage_half_extents"] == [0.1, 0.1, 0.05, 0.2, 0.3, 0.1]  # flat, 3 per stage
    assert isinstance(params["max_episode_steps"], int)
    back = task_config_from_params(params)
    assert back == task and back.num_stages == 2
    # a subset keeps the rest of the base
    partial = task_config_from_params({"distance_threshold": 0.02}, base=task)
    assert partial == task.replace(distance_threshold=0.02)


@pytest.mark.parametrize("params, message", [
    ({"stage_half_extents": [0.1, 0.1]}, "3 values (m) per stage, got 2"),
    ({"stage_half_extents": []}, "3 values (m) per stage, got 0"),
    ({"goal_center": [0.5, 0.0]}, "goal_center must have 3 values"),
    ({"distance_threshold": 0.0}, "distance_threshold must be > 0"),
])
def test_task_config_from_bad_parameters_names_the_parameter(params, message):
    from iiwa_rl_sim.config import ConfigError, task_config_from_params

    with pytest.raises(ConfigError, match=re.escape(message)):
        task_config_from_params(params)


def test_rollout_takes_a_training_config(tmp_path, capsys):
    """``iiwa-rl rollout --config YAML``: the config's own sim and task (here the deploy
    screening candidate: a 30-step dwell, so the zero action reaches nothing in 2 Stage-1
    episodes); a bad file is one line, exit 2."""
    from iiwa_rl_policy.cli.main import main

    cfg = Path(__file__).resolve().parents[1] / "experiments" / "screening" / "deploy_a.yaml"
    assert main(["rollout", "--policy", "zero", "--episodes", "2", "--config", str(cfg), "--json"]) == 0
    import json

    out = json.loads(capsys.readouterr().out)
    assert out["success_rate"] == 0.0 and out["mean_steps"] == 500.0
    bad = tmp_path / "bad.yaml"
    bad.write_text("task: {success_dwell_steps: 0}\n")
    assert main(["rollout", "--config", str(bad)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "success_dwell_steps" in err, err
