"""The safe SAC actor (no unpickling) equals SB3's deterministic predict; bad files fail clearly."""

import io
import re
import pickle
import shutil
import struct
import time
import tracemalloc
import zipfile

import numpy as np
import pytest
import torch

from iiwa_rl_policy.actor import INPUT_DIM, load_actor, model_task_config
from iiwa_rl_policy.model_zip import ModelFormatError
from iiwa_rl_sim.env import IiwaReachEnv

REPO = __import__("pathlib").Path(__file__).resolve().parents[1]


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


def _deflated_pth(obj) -> bytes:
    """A torch archive re-packed with deflated records (torch.save never writes those)."""
    src = zipfile.ZipFile(io.BytesIO(_pth(obj)))
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for zi in src.infolist():
            zf.writestr(zi.filename, src.read(zi))
    return out.getvalue()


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
        ({"policy.pth": b"not a torch file"}, "policy.pth is not a torch archive"),
        ({"policy.pth": pickle.dumps({"actor.mu.weight": [0.0]})}, "policy.pth is a raw pickle"),
        ({"policy.pth": pickle.dumps(Evil(), protocol=2)}, "policy.pth is a raw pickle"),
        ({"policy.pth": _pth({"x": Evil()})}, "asks for the Python global builtins.print"),
        ({"policy.pth": _pth({"x": torch.nn.Linear(2, 2)})}, "global torch.nn.modules.linear.Linear"),
        ({"policy.pth": _deflated_pth(_state())}, "compressed records"),
        ({"policy.pth": _pth(_state())[:200]}, "policy.pth is a truncated or corrupt torch archive"),
        ({"policy.pth": _pth({"critic.qf0.0.weight": torch.zeros(2, 2)})}, "no actor.latent_pi"),
        ({"policy.pth": _pth(_state(first_in=20))}, r"expected \(\*, 23\)"),
        ({"policy.pth": _pth(_state(out=6))}, r"actor.mu.weight has shape \(6, 16\)"),
        ({"policy.pth": _pth(_state(nan=True))}, "NaN"),
        ({"policy.pth": _pth(_state()), "data": '{"use_sde": true}'}, "gSDE"),
        ({"policy.pth": _pth(_state()), "data": '{"policy_kwargs": {"activation_fn": "<class \'torch.nn.Tanh\'>"}}'}, "activation"),
    ],
)
def test_bad_model_files_give_one_line_errors(tmp_path, members, message, capfd):
    path = tmp_path / "m.zip"
    if members is not None:
        _zip(path, members)
    with pytest.raises(ModelFormatError, match=message) as err:
        load_actor(path)
    _one_safe_line(str(err.value))
    assert not capfd.readouterr().err  # no warning either (a second stderr line in the node)


def _one_safe_line(msg: str) -> None:
    """One line, and never the advice to load without weights_only."""
    assert "\n" not in msg, msg
    assert not re.search(r"weights_only\W*(set to|=)\W*False|trust|add_safe_globals", msg), msg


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


# ---------------------------------------------------------------------- hostile files
def _refused_with_bounded_memory(path, match: str, limit: int = 8 * 2**20):
    tracemalloc.start()
    t0 = time.perf_counter()
    try:
        with pytest.raises(ModelFormatError, match=match) as err:
            load_actor(path)
        took = time.perf_counter() - t0
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    _one_safe_line(str(err.value))
    assert peak < limit, f"peak {peak / 2**20:.1f} MiB"
    assert took < 2.0, f"{took:.2f} s"
    return str(err.value)


def test_zip_bomb_is_refused_from_the_directory(zip_bomb):
    """policy.pth declares 1 GiB: refused before a byte is inflated (today: 2.36 GB, 12.8 s)."""
    from iiwa_rl_policy.model_zip import MAX_MEMBER_BYTES

    assert zip_bomb.stat().st_size < 8 * 2**20 and zipfile.ZipFile(zip_bomb).getinfo("policy.pth").file_size == 2**30
    msg = _refused_with_bounded_memory(zip_bomb, "policy.pth would inflate to 1073741824 bytes")
    assert f"{MAX_MEMBER_BYTES / 2**20:g} MiB cap" in msg


def test_a_member_larger_than_declared_is_never_inflated_past_it(zip_bomb, tmp_path):
    """The same 1 GiB stream under a directory that declares 1000 bytes: the read stops at
    1000 (wrong CRC: corrupt; right CRC for those bytes: not a torch archive)."""
    from zipbombs import lying_zip

    bad_crc = lying_zip(zip_bomb, tmp_path / "crc.zip", 1000, crc=0)
    _refused_with_bounded_memory(bad_crc, "corrupt zip: policy.pth fails its CRC-32 check")
    good_crc = lying_zip(zip_bomb, tmp_path / "lie.zip", 1000)
    _refused_with_bounded_memory(good_crc, "policy.pth is not a torch archive")


def test_the_cap_is_far_above_a_real_model():
    from iiwa_rl_policy.model_zip import MAX_MEMBER_BYTES, MAX_ZIP_BYTES

    bundled = REPO / "models" / "curriculum_sac_her" / "best_model.zip"
    infos = zipfile.ZipFile(bundled).infolist()
    assert max(zi.file_size for zi in infos) * 50 < MAX_MEMBER_BYTES
    assert sum(zi.file_size for zi in infos) * 50 < MAX_ZIP_BYTES


def _cut_points(path):
    """Where a copy of an SB3 zip can end: inside the first member, mid-file, inside the
    central directory, one byte short, and just after the last inner .pth archive (there
    Python's zipfile finds that archive's own directory and lists *its* members)."""
    size = path.stat().st_size
    infos = zipfile.ZipFile(path).infolist()
    after_last_pth = next(zi.header_offset for zi in infos if zi.filename == "_stable_baselines3_version")
    return {"first member": 100, "half": size // 2, "directory": size - 200, "one byte": size - 1,
            "after the last .pth": after_last_pth}


def test_truncated_zips_are_said_to_be_truncated(tiny_model, tmp_path):
    raw = tiny_model.read_bytes()
    for where, cut in _cut_points(tiny_model).items():
        path = tmp_path / "cut.zip"
        path.write_bytes(raw[:cut])
        with pytest.raises(ModelFormatError, match="truncated or corrupt zip") as err:
            load_actor(path)
        _one_safe_line(str(err.value))


def test_a_damaged_member_fails_its_crc_check(tiny_model, tmp_path):
    raw = bytearray(tiny_model.read_bytes())
    zi = zipfile.ZipFile(tiny_model).getinfo("policy.pth")
    n, e = struct.unpack("<HH", raw[zi.header_offset + 26 : zi.header_offset + 30])
    raw[zi.header_offset + 30 + n + e + zi.compress_size // 2] ^= 0xFF
    path = tmp_path / "damaged.zip"
    path.write_bytes(bytes(raw))
    with pytest.raises(ModelFormatError, match="corrupt zip: policy.pth fails its CRC-32 check") as err:
        load_actor(path)
    _one_safe_line(str(err.value))


@pytest.mark.parametrize("text, where", [
    ("task: !!python/object/apply:os.system ['echo unsafe']\n", "tag"),
    ("task:\n  velocity_scale: [0.1\n", "line 3"),
])
def test_a_bad_yaml_config_beside_the_model_is_one_line(tmp_path, text, where):
    shutil.copy(_zip(tmp_path / "m.zip", {"policy.pth": _pth(_state())}), tmp_path / "best_model.zip")
    (tmp_path / "best_model.config.yaml").write_text(text)
    with pytest.raises(ModelFormatError, match="not valid YAML") as err:
        model_task_config(tmp_path / "best_model.zip")
    _one_safe_line(str(err.value))
    assert where in str(err.value)


def test_evaluate_refuses_hostile_models_in_one_line(zip_bomb, tmp_path, capsys):
    """``iiwa-rl evaluate``: the bomb with a SAC config beside it (the safe actor) and
    without one (SB3's loader, which reads every member: the whole zip is checked first)."""
    from iiwa_rl_policy.cli.main import main

    sac = tmp_path / "sac"
    sac.mkdir()
    shutil.copy(zip_bomb, sac / "best_model.zip")
    (sac / "best_model.config.yaml").write_text("algo: curriculum-sac-her\n")
    bare = tmp_path / "bare"
    bare.mkdir()
    shutil.copy(zip_bomb, bare / "best_model.zip")
    for path in (sac / "best_model.zip", bare / "best_model.zip"):
        assert main(["evaluate", str(path), "--episodes", "1"]) == 2
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and "policy.pth would inflate to 1073741824 bytes" in err, err
