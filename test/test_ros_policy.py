"""policy_node over real DDS: commands from the safe actor, bad models, command timeout."""

import time
import zipfile

import numpy as np
import pytest

from iiwa_rl_sim.ros import launcher


def _latched_goal_pub(probe, goal):
    from geometry_msgs.msg import PointStamped

    from iiwa_rl_sim.ros.qos import LATCHED_QOS

    pub = probe.node.create_publisher(PointStamped, "/curriculum/goal", LATCHED_QOS)
    msg = PointStamped()
    msg.header.frame_id = "world"
    msg.point.x, msg.point.y, msg.point.z = goal
    pub.publish(msg)
    return pub


class _Evil:
    def __reduce__(self):
        return (print, ("unpickled!",))


@pytest.mark.parametrize("kind", ["missing", "not_zip", "wrong_shape", "zip_bomb", "evil_global"])
def test_bad_model_exits_nonzero_with_reason(tmp_path, domain_id, kind, request):
    import io
    import shutil

    import torch

    path = tmp_path / "bad.zip"
    if kind == "zip_bomb":  # policy.pth inflates to 1 GiB: refused from the zip directory
        shutil.copy(request.getfixturevalue("zip_bomb"), path)
    elif kind == "evil_global":
        buf = io.BytesIO()
        torch.save({"x": _Evil()}, buf)
        with zipfile.ZipFile(path, "w") as zf:
            zf.writestr("policy.pth", buf.getvalue())
    elif kind == "not_zip":
        path.write_text("not a model")
    elif kind == "wrong_shape":
        buf = io.BytesIO()
        torch.save({"actor.latent_pi.0.weight": torch.zeros(8, 20), "actor.latent_pi.0.bias": torch.zeros(8),
                    "actor.mu.weight": torch.zeros(7, 8), "actor.mu.bias": torch.zeros(7)}, buf)
        with zipfile.ZipFile(path, "w") as zf:
            zf.writestr("policy.pth", buf.getvalue())
    argv = launcher.node_command("policy", extra=["--model", str(path)])
    proc = launcher.start(argv, domain_id)
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 2, out
    reason = {"missing": "model file not found", "not_zip": "not a zip file", "wrong_shape": "expected (*, 23)",
              "zip_bomb": "policy.pth would inflate to 1073741824 bytes, over the 128 MiB cap",
              "evil_global": "asks for the Python global builtins.print"}[kind]
    errors = [line for line in out.splitlines() if line.startswith("policy_node: error:")]
    assert len(errors) == 1 and reason in errors[0], out
    assert out.strip().splitlines() == errors, out  # the only output
    assert "Traceback" not in out


@pytest.mark.timing
def test_policy_commands_and_killing_it_zeroes_torque(stack, probe, tiny_model):
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    js, cmds, kill_time = [], [], []
    # each sample with the sim's own send time (the DDS source timestamp, realtime ns): the
    # probe takes its backlog only when the test spins it, so its callback time is no clock
    probe.node.create_subscription(JointState, "joint_states",
                                   lambda m, info: js.append((info["source_timestamp"] / 1e9, m)), 5000)
    probe.node.create_subscription(Float64MultiArray, "effort_controller/commands",
                                   lambda m, info: cmds.append((info["source_timestamp"] / 1e9, m)), 1000)
    _latched_goal_pub(probe, (0.6, 0.1, 0.3))
    stack.start("sim", {"command_timeout": 0.05})
    policy = stack.start("policy", extra=["--model", str(tiny_model)])
    probe.wait_for(lambda: len(cmds) > 60, 60, "policy commands")
    # commands are N·m = 300 · a with a in [-1, 1], and the sim applies them
    values = np.array([m.data for _, m in cmds[-30:]])
    assert values.shape[1] == 7 and np.abs(values).max() <= 300.0 and np.abs(values).max() > 1.0
    rate = (len(cmds) - 31) / (cmds[-1][0] - cmds[30][0])
    assert 40 <= rate <= 80, f"policy rate {rate:.1f} Hz"  # 60 Hz, by the policy node's own send times
    probe.wait_for(lambda: js and any(js[-1][1].effort), 10, "non-zero applied torque")  # the probe may discover the sim late
    t_kill = time.time()  # realtime, as the source timestamps
    policy.kill()
    policy.wait(10)
    probe.wait_for(lambda: js and not any(js[-1][1].effort), 5, "zero torque after the policy died")
    # the first sample the sim sent with zero torque after the kill
    first_zero = next(t for t, m in js if t >= t_kill and not any(m.effort))
    print(f"zero torque sent {1e3 * (first_zero - t_kill):.1f} ms after the kill")
    # the sim never holds a command longer than command_timeout (50 ms) after it arrived, and
    # the last command arrived before the kill; the margin is the sim's own tick under load
    # (one tick is 4.2 ms; ticks come up to ~0.1 s late at load 4-6 on 2 cores)
    assert first_zero - t_kill <= 0.05 + 0.1, first_zero - t_kill
    assert "applying zero torque" in stack.log("sim")


def test_policy_stops_commanding_when_inputs_go_stale(stack, probe, tiny_model):
    from std_msgs.msg import Float64MultiArray
    from std_srvs.srv import SetBool

    from diagnostic_msgs.msg import DiagnosticArray

    cmds, diags = [], []
    probe.node.create_subscription(Float64MultiArray, "effort_controller/commands", lambda m: cmds.append(time.monotonic()), 1000)
    probe.node.create_subscription(
        DiagnosticArray, "/diagnostics",
        lambda m: diags.extend((time.monotonic(), s.message) for s in m.status if s.name.startswith("policy_node")), 10)
    stack.start("sim")
    stack.start("policy", extra=["--model", str(tiny_model)])
    probe.wait_for(lambda: diags, 60, "the policy node's diagnostics")
    probe.spin_for(1.0)
    assert not cmds, "commanded without a goal"
    assert diags[-1][1].startswith("not commanding"), diags[-1]
    _latched_goal_pub(probe, (0.6, 0.0, 0.35))
    probe.wait_for(lambda: len(cmds) > 10, 30, "commands once the goal is known")
    probe.wait_for(lambda: diags[-1][1].startswith("commanding at"), 10, "diagnostics: commanding")
    probe.call(SetBool, "/sim/pause", SetBool.Request(data=True))  # no more joint states
    t_pause = time.monotonic()
    # the node's own account (diagnostics, once a period) turns to "not commanding" ...
    probe.wait_for(lambda: diags[-1][0] > t_pause and diags[-1][1].startswith("not commanding"), 20,
                   "diagnostics: not commanding after the pause")
    # ... and the commands still in flight to this (possibly slow, loaded) probe drain;
    # then none for 1 s. A policy that kept commanding at 60 Hz never leaves a 0.5 s gap.
    probe.wait_for(lambda: time.monotonic() - cmds[-1] > 0.5, 10, "a gap in the commands after the pause")
    n = len(cmds)
    probe.spin_for(1.0)
    assert len(cmds) == n, "kept commanding on stale inputs"


@pytest.mark.timing
def test_policy_diagnostics(stack, probe):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

    diags = []  # the policy node's reports (the sim node reports its safety on /diagnostics too)
    probe.node.create_subscription(
        DiagnosticArray, "/diagnostics",
        lambda m: diags.append(m) if any(s.name.startswith("policy_node") for s in m.status) else None, 10)
    _latched_goal_pub(probe, (0.6, 0.0, 0.35))
    stack.start("sim")
    stack.start("policy", {"policy": "scripted"})

    def ok(d):
        return any(s.level == DiagnosticStatus.OK and s.name.startswith("policy_node") for s in d.status)

    # two OK reports in a row: the second covers a full period of commanding
    probe.wait_for(lambda: len(diags) >= 2 and ok(diags[-1]) and ok(diags[-2]), 60, "two OK diagnostics reports")
    status = [s for s in diags[-1].status if s.name.startswith("policy_node")][0]
    values = {kv.key: kv.value for kv in status.values}
    assert values["policy"] == "scripted" and float(values["loop_p99_ms"]) > 0
    assert 40 < float(values["command_rate_hz"]) < 80, values


def test_policy_applies_the_models_per_joint_torque_scale(stack, probe, tiny_model, tmp_path):
    """A model trained with task.torque_scale: the node commands scale · a, per joint."""
    import shutil

    from std_msgs.msg import Float64MultiArray

    from iiwa_rl_policy.training.config import TrainConfig

    scale = [300.0, 300.0, 300.0, 300.0, 10.0, 6.5, 0.36]
    model = tmp_path / "scaled.zip"
    shutil.copy(tiny_model, model)
    TrainConfig.from_dict({"task": {"torque_scale": scale}}).save(tmp_path / "scaled.config.yaml")
    cmds = []
    probe.node.create_subscription(Float64MultiArray, "effort_controller/commands", lambda m: cmds.append(list(m.data)), 1000)
    _latched_goal_pub(probe, (0.6, 0.1, 0.3))
    stack.start("sim")
    stack.start("policy", extra=["--model", str(model)])
    probe.wait_for(lambda: len(cmds) > 30, 60, "policy commands")
    values = np.abs(np.array(cmds[5:]))
    assert (values <= np.array(scale) + 1e-9).all(), values.max(axis=0)
    # the tiny model's actions are not small: unscaled, joints 5-7 would far exceed their scale
    assert values[:, :4].max() > 10.0 and values[:, 6].max() > 0.0


def test_policy_takes_the_physics_from_the_models_config(stack, probe, tiny_model, tmp_path):
    """A model trained with per-joint torque limits and a 120 Hz policy: the node scales and
    clips each joint to its own limit and acts every 2nd sample, although the parameters (policy.yaml
    style) say 300 N·m and 4 — those are only the fallback, named in a warning."""
    import shutil

    from std_msgs.msg import Float64MultiArray

    from iiwa_rl_policy.training.config import TrainConfig

    limits = [8.0, 8.0, 8.0, 8.0, 2.0, 1.0, 0.5]
    model = tmp_path / "limited.zip"
    shutil.copy(tiny_model, model)
    TrainConfig.from_dict({"sim": {"joint_torque_limits": limits, "policy_hz": 120.0}}).save(
        tmp_path / "limited.config.yaml")
    cmds = []
    probe.node.create_subscription(Float64MultiArray, "effort_controller/commands", lambda m: cmds.append(list(m.data)), 1000)
    _latched_goal_pub(probe, (0.6, 0.1, 0.3))
    stack.start("sim")
    stack.start("policy", params={"max_torque": 300.0, "decimation": 4}, extra=["--model", str(model)])
    probe.wait_for(lambda: len(cmds) > 30, 60, "policy commands")
    values = np.abs(np.array(cmds[5:]))
    assert (values <= np.array(limits) + 1e-9).all(), values.max(axis=0)
    # a = ±1 is each joint's limit (no torque_scale): the same actions that the 300 N·m
    # scale turns into > 10 N·m on joints 1-4 (test above) stay within limit · |a| here
    assert 0.0 < values[:, :4].max() < 8.0, values.max(axis=0)
    log = stack.log("policy")
    assert "decimation 2, 240 Hz, torque limit (8, 8, 8, 8, 2, 1, 0.5) N·m" in log, log
    assert "parameter decimation=4 ignored: the model was trained with 2" in log, log
