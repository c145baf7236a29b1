"""The SBX backend (``iiwa-rl train --backend sbx``): SAC from SBX, the JAX port of SB3 by
its authors (``pip install .[sbx]``), behind the same trainer, configs, protocol and files.

What differs from the SB3 path, and why:

* the networks and their update are JAX's (``sbx.SAC``), with the same replay buffer
  (our :class:`~iiwa_rl_policy.training.her.GoalTerminalHerReplayBuffer`: SBX samples
  through SB3's buffer API), the same env, curriculum, callbacks, evaluation and
  checkpoints (an SBX model pickles like an SB3 one);
* ``best_model.zip`` / ``final_model.zip`` are written in SB3's format for the actor —
  ``policy.pth`` holding ``actor.latent_pi.*`` / ``actor.mu.*`` / ``actor.log_std.*`` tensors
  and a plain ``data`` JSON — so the policy node, ``iiwa-rl evaluate`` and the robustness
  suite load them weights-only, exactly as an SB3 model; the native SBX file (needed to
  continue training, it holds pickles) is ``<name>.sbx.zip`` beside it;
* XLA is limited to one intra-op thread (the project's one-thread-per-run rule), set
  before JAX is first imported, and keeps its compilations on disk between runs
  (``~/.cache/iiwa_rl/jax``; ``IIWA_RL_JAX_CACHE`` moves it, ``=off`` turns it off).
"""

from __future__ import annotations

import io
import json
import os
import zipfile
from pathlib import Path
from typing import Any

from iiwa_rl_policy.fileio import atomic_path

#: What a missing SBX says.
INSTALL_HINT = "the sbx backend needs SBX and JAX: pip install '.[sbx]' (sbx-rl)"


def limit_threads(n: int = 1) -> None:
    """One XLA CPU thread per run (must run before ``import jax``; later calls are no-ops)."""
    flags = os.environ.get("XLA_FLAGS", "")
    if "intra_op_parallelism_threads" not in flags:
        os.environ["XLA_FLAGS"] = (flags + f" --xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads={n}").strip()


#: Where XLA's compiled programs are kept between runs (JAX's persistent compilation
#: cache); ``IIWA_RL_JAX_CACHE`` overrides it, ``IIWA_RL_JAX_CACHE=off`` turns it off.
DEFAULT_JAX_CACHE = Path.home() / ".cache" / "iiwa_rl" / "jax"


def compilation_cache_dir() -> Path | None:
    value = os.environ.get("IIWA_RL_JAX_CACHE", str(DEFAULT_JAX_CACHE))
    return None if value.strip().lower() in ("", "off", "0", "none") else Path(value)


def enable_compilation_cache() -> Path | None:
    """Keep XLA's compilations on disk (:func:`compilation_cache_dir`), every one however
    short: a run's ~70 compilations cost 10–20 s of its start (a third of a 20k-step
    `fast` run's overhead); a later run of the same shapes loads them instead. The cache
    is keyed by the program, the JAX version and the CPU, so a stale entry is never used."""
    import jax

    where = compilation_cache_dir()
    if where is not None:
        jax.config.update("jax_compilation_cache_dir", str(where))
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
        jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    return where


def sac_class():
    """:class:`sbx.SAC` with :func:`numpy_explore` behind ``rollout_actor = "numpy"``
    (loads and saves as ``sbx.SAC``), or ImportError with :data:`INSTALL_HINT`."""
    limit_threads()
    try:
        from sbx import SAC
    except ImportError as exc:
        raise ImportError(f"{INSTALL_HINT} ({exc})") from exc
    enable_compilation_cache()
    return _with_rollout_actor(SAC)


_CLASSES: dict = {}


def _with_rollout_actor(base):
    if base not in _CLASSES:

        class SAC(base):
            """SBX's SAC; with ``rollout_actor = "numpy"`` (``sac.rollout_actor``) the
            exploration actions of the rollouts come from :func:`numpy_explore`."""

            rollout_actor = "backend"

            def predict(self, observation, state=None, episode_start=None, deterministic=False):
                if deterministic or self.rollout_actor != "numpy":
                    return super().predict(observation, state, episode_start, deterministic)
                return numpy_explore(self, observation), state

            def _excluded_save_params(self) -> list[str]:
                return [*super()._excluded_save_params(), "_numpy_actor"]

        _CLASSES[base] = SAC
    return _CLASSES[base]


def numpy_explore(model, observation) -> "np.ndarray":
    """SAC's exploration action ``tanh(mean + std · ε)``, ε ~ N(0, 1), for a batch of dict
    observations (n_envs, …), computed in NumPy float32 from the actor's current weights
    (copied from the JAX state whenever training has replaced it) — the distribution SBX's
    ``predict(deterministic=False)`` samples, without its two JAX dispatches per step
    (0.9 ms here, 4 ms at load 4: a fifth of a `fast` run's rollout time). ε comes from
    NumPy's global generator (seeded by the run, saved in checkpoints), not from the
    policy's JAX key, so a run differs from a ``rollout_actor: backend`` run of the same seed."""
    import numpy as np

    policy = model.policy
    cache = getattr(model, "_numpy_actor", None)
    if cache is None or cache[0] is not policy.actor_state:
        params = policy.actor_state.params
        params = params.get("params", params)
        dense = sorted((k for k in params if k.startswith("Dense_")), key=lambda k: int(k.split("_")[1]))
        layers = [(np.asarray(params[k]["kernel"], dtype=np.float32), np.asarray(params[k]["bias"], dtype=np.float32))
                  for k in dense]
        cache = (policy.actor_state, layers)
        model._numpy_actor = cache
    layers = cache[1]
    keys = list(model.observation_space.keys())
    first = model.observation_space[keys[0]]
    vectorized = np.asarray(observation[keys[0]]).ndim > len(first.shape)
    x = np.concatenate([np.asarray(observation[k], dtype=np.float32).reshape(-1, *model.observation_space[k].shape)
                        for k in keys], axis=1)
    for w, b in layers[:-2]:
        x = np.maximum(x @ w + b, np.float32(0.0))
    mean = x @ layers[-2][0] + layers[-2][1]
    log_std = np.clip(x @ layers[-1][0] + layers[-1][1], -20.0, 2.0)
    eps = np.random.standard_normal(mean.shape).astype(np.float32)
    actions = np.clip(np.tanh(mean + np.exp(log_std) * eps), -1.0, 1.0)
    actions = policy.unscale_action(actions)
    return actions if vectorized else actions[0]


def actor_state_dict(model) -> dict[str, Any]:
    """The SBX SAC actor's weights under SB3's names, as torch tensors: flax ``Dense_i``
    (kernel (in, out)) -> ``actor.latent_pi.{2i}.weight`` (out, in); the layer after the
    hidden ones is the mean (``actor.mu``), the last the log-std (``actor.log_std``)."""
    import numpy as np
    import torch

    params = model.policy.actor_state.params
    params = params.get("params", params)
    dense = sorted((k for k in params if k.startswith("Dense_")), key=lambda k: int(k.split("_")[1]))
    if len(dense) < 3:
        raise ValueError(f"an SBX SAC actor has hidden layers, a mean and a log-std layer; got {dense}")

    def t(x) -> torch.Tensor:
        return torch.tensor(np.asarray(x, dtype=np.float32))

    out: dict[str, Any] = {}
    for i, name in enumerate(dense[:-2]):
        out[f"actor.latent_pi.{2 * i}.weight"] = t(params[name]["kernel"]).T.contiguous()
        out[f"actor.latent_pi.{2 * i}.bias"] = t(params[name]["bias"])
    for name, key in zip(dense[-2:], ("actor.mu", "actor.log_std")):
        out[f"{key}.weight"] = t(params[name]["kernel"]).T.contiguous()
        out[f"{key}.bias"] = t(params[name]["bias"])
    return out


def safe_actor(model):
    """The SBX model's deterministic actor as the policy node runs it
    (:class:`~iiwa_rl_policy.actor.SafeActor`, from :func:`actor_state_dict`): the trainer's
    evaluations use it instead of ``model.predict``, one JAX dispatch per step."""
    from iiwa_rl_policy.actor import SafeActor, actor_tensors
    from iiwa_rl_sim.observation import GOAL_DIM

    source = "the SBX model in training"
    obs_dim = int(model.observation_space["observation"].shape[0])
    hidden, mu = actor_tensors(actor_state_dict(model), source, 2 * GOAL_DIM + obs_dim)
    return SafeActor(hidden, mu, source, obs_dim)


def save(model, path: Path) -> None:
    """``path``: the actor in SB3's zip format (weights only); ``<stem>.sbx.zip``: the whole
    SBX model (to resume or fine-tune)."""
    import torch

    path = Path(path)
    model.save(native_path(path))
    buf = io.BytesIO()
    torch.save(actor_state_dict(model), buf)
    data = {
        "backend": "sbx",
        "policy_kwargs": {"net_arch": list(model.policy.net_arch_pi), "activation_fn": "ReLU"},
        "action_space": {"_shape": list(model.action_space.shape)},
        "use_sde": False,
        "num_timesteps": int(model.num_timesteps),
    }
    with atomic_path(path) as tmp, zipfile.ZipFile(tmp, "w") as zf:
        zf.writestr("data", json.dumps(data))
        zf.writestr("policy.pth", buf.getvalue())


def native_path(path: Path) -> Path:
    """``best_model.zip`` -> ``best_model.sbx.zip``."""
    path = Path(path)
    return path.with_name(path.stem + ".sbx.zip")
