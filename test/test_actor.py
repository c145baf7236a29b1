"""The safe SAC actor (no unpickling) equals SB3's deterministic predict; bad files fail clearly."""

import io
import zipfile

import numpy as np
import pytest
import torch

from iiwa_rl_policy.actor import INPUT_DIM, ModelFormatError, load_actor, model_task_config
from iiwa_rl_sim.env import IiwaReachEnv


def test_actor_equals_sb3_predict(tiny_model):
    from stable_baselines3 import SAC

    model = SAC.load(tiny_model, device="cpu")
    actor = load_actor(tiny_model)
    assert actor.hidden_sizes == [64, 64]
    env = IiwaReachEnv(stage=3)
    rng = np.random.default_rng(0)
    worst = 0.0
    try:
        obs, _ = env.reset(seed=0)
        for i in range(400):
            if i % 2:  # real observations along a random trajectory ...
                obs, _, term, trunc, _ = env.step(rng.uniform(-1, 1, 7))
                if term or trunc:
                    obs, _ = env.reset()
                o = obs
            else:  # ... and wide random ones that saturate the tanh
                o = {k: (v + rng.normal(scale=3.0, size=v.shape)).astype(np.float32) for k, v in obs.items()}
            expected, _ = model.predict(o, deterministic=True)
            got = actor.act(o)
            worst = max(worst, float(np.abs(expected - got).max()))
    finally:
        env.close()
    assert worst <= 1e-6, worst
    # the check is not a tautology: a different model gives different actions
    other = SAC("MultiInputPolicy", IiwaReachEnv(), policy_kwargs=dict(net_arch=[64, 64]), seed=1, device="cpu")
    assert np.abs(other.predict(o, deterministic=True)[0] - got).max() > 1e-3


def _zip(path, members: dict) -> str:
    with zipfile.ZipFile(path, "w") as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    return str(path)


def _pth(obj) -> bytes:
    buf = io.BytesIO()
    torch.save(obj, buf)
    return buf.getvalue()


class Evil:
    """Unpickling this would run code; weights_only refuses it."""

    def __reduce__(self):
        return (print, ("unpickled!",))


def _state(first_in=INPUT_DIM, hidden=16, out=7, nan=False):
    s = {
        "actor.latent_pi.0.weight": torch.randn(hidden, first_in),
        "actor.latent_pi.0.bias": torch.zeros(hidden),
        "actor.latent_pi.2.weight": torch.randn(hidden, hidden),
        "actor.latent_pi.2.bias": torch.zeros(hidden),
        "actor.mu.weight": torch.randn(out, hidden),
        "actor.mu.bias": torch.zeros(out),
    }
    if nan:
        s["actor.mu.bias"][0] = float("nan")
    return s


@pytest.mark.parametrize(
    "members, message",
    [
        (None, "not found"),
        ({"data": "{}"}, "no policy.pth"),
        ({"policy.pth": b"not a torch file"}, "not a plain tensor state_dict"),
        ({"policy.pth": _pth({"x": Evil()})}, "not a plain tensor state_dict"),
        ({"policy.pth": _pth({"critic.qf0.0.weight": torch.zeros(2, 2)})}, "no actor.latent_pi"),
        ({"policy.pth": _pth(_state(first_in=20))}, r"expected \(\*, 23\)"),
        ({"policy.pth": _pth(_state(out=6))}, r"actor.mu.weight has shape \(6, 16\)"),
        ({"policy.pth": _pth(_state(nan=True))}, "NaN"),
        ({"policy.pth": _pth(_state()), "data": '{"use_sde": true}'}, "gSDE"),
        ({"policy.pth": _pth(_state()), "data": '{"policy_kwargs": {"activation_fn": "<class \'torch.nn.Tanh\'>"}}'}, "activation"),
    ],
)
def test_bad_model_files_give_one_line_errors(tmp_path, members, message):
    path = tmp_path / "m.zip"
    if members is not None:
        _zip(path, members)
    with pytest.raises(ModelFormatError, match=message) as err:
        load_actor(path)
    assert "\n" not in str(err.value)


def test_not_a_zip(tmp_path):
    p = tmp_path / "m.zip"
    p.write_text("hello")
    with pytest.raises(ModelFormatError, match="not a zip"):
        load_actor(p)


def test_a_valid_handmade_state_dict_loads(tmp_path):
    actor = load_actor(_zip(tmp_path / "m.zip", {"policy.pth": _pth(_state())}))
    a = actor.act({"observation": np.zeros(17), "achieved_goal": np.zeros(3), "desired_goal": np.zeros(3)})
    assert a.shape == (7,) and np.all(np.abs(a) <= 1)


def test_task_config_found_beside_the_model(tmp_path):
    # a run's best_model.config.yaml: the paper profile's raw velocities, resolved
    (tmp_path / "best_model.config.yaml").write_text("profile: paper\n")
    task, source = model_task_config(tmp_path / "best_model.zip")
    assert task.velocity_scale == 1.0 and "best_model.zip" in source
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "config.yaml").write_text("task:\n  velocity_scale: 0.25\n")
    assert model_task_config(tmp_path / "sub" / "m.zip")[0].velocity_scale == 0.25
    task, source = model_task_config(tmp_path / "nothing" / "m.zip")
    assert task.velocity_scale == 0.1 and "defaults" in source
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "config.yaml").write_text("task:\n  velocity_scale: -3\n")
    with pytest.raises(ModelFormatError, match="unusable"):
        model_task_config(tmp_path / "bad" / "m.zip")


def test_scripted_reacher_reaches_stage3_goals():
    from iiwa_rl_policy.scripted import ScriptedReacher

    env, pol = IiwaReachEnv(stage=3), ScriptedReacher()
    try:
        for seed in range(3):
            obs, _ = env.reset(seed=seed)
            for _ in range(500):
                obs, _, term, trunc, info = env.step(pol(obs))
                if term or trunc:
                    break
            assert info["is_success"], f"seed {seed}: scripted controller missed the goal"
    finally:
        env.close(), pol.close()


def test_actor_with_previous_action_in_the_observation(tmp_path):
    """A model trained with ``prev_action_in_obs`` (observation 24): the safe actor, given
    the resolved task config, equals SB3's predict; the 17-d default shape is refused."""
    from stable_baselines3 import SAC

    from iiwa_rl_sim.config import TaskConfig

    task = TaskConfig(prev_action_in_obs=True, action_rate_penalty=0.5)
    env = IiwaReachEnv(task_config=task, stage=3)
    model = SAC("MultiInputPolicy", env, policy_kwargs=dict(net_arch=[32, 32]), seed=3, device="cpu")
    path = tmp_path / "best_model.zip"
    model.save(path)
    (tmp_path / "best_model.config.yaml").write_text(
        "task:\n  prev_action_in_obs: true\n  action_rate_penalty: 0.5\n")
    resolved, _ = model_task_config(path)
    assert resolved.prev_action_in_obs
    actor = load_actor(path, obs_dim=24)
    obs, _ = env.reset(seed=1)
    rng = np.random.default_rng(2)
    for _ in range(50):
        obs, *_ = env.step(rng.uniform(-1, 1, 7))
        assert obs["observation"].shape == (24,)
        np.testing.assert_allclose(actor.act(obs), model.predict(obs, deterministic=True)[0], atol=1e-6)
    env.close()
    with pytest.raises(ModelFormatError, match="observation 17"):
        load_actor(path)
