"""The SAC actor from an SB3 ``.zip``, loaded without unpickling anything — pure torch.

An SB3 model zip holds ``data`` (JSON; some entries carry base64 pickles, never touched
here), ``policy.pth`` (a ``state_dict``), optimizer states and versions. We read **only**
``policy.pth``, with ``torch.load(weights_only=True)`` (tensors and plain containers,
no code), plus, for checks, the plain-JSON fields of ``data``; then rebuild the one
architecture we train, SAC ``MultiInputPolicy``:

* features: SB3's ``CombinedExtractor`` flattens the Dict observation in **sorted key
  order** — ``achieved_goal`` (3), ``desired_goal`` (3), ``observation`` (17) = 23 inputs;
* ``actor.latent_pi``: Linear/ReLU pairs (``latent_pi.0``, ``latent_pi.2``, ...; sizes
  read from the tensors, e.g. [256, 256]);
* ``actor.mu``: Linear to the 7 action means; the deterministic action is ``tanh(mu)``
  (the mode of SB3's squashed Gaussian), in [-1, 1]^7.

Anything else — a missing file, no ``policy.pth``, other key names, shapes that do not
chain, gSDE, a non-ReLU activation, NaN weights — raises :class:`ModelFormatError` with
one line that says what is wrong.

Untrusted files are refused before they cost memory or run code, each with one line
naming what was refused: the zip by :mod:`iiwa_rl_policy.model_zip` (size caps, a
truncated or corrupt zip), ``policy.pth`` by :mod:`iiwa_rl_policy.model_weights` (torch's
archive of stored records only, weights only, the refused global named).
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import torch

from iiwa_rl_policy.model_weights import load_state_dict
from iiwa_rl_policy.model_zip import ModelFormatError, read_model_members
from iiwa_rl_sim.config import NUM_JOINTS
from iiwa_rl_sim.observation import GOAL_DIM, OBS_DIM

#: CombinedExtractor order (gymnasium.spaces.Dict sorts its keys) and sizes.
OBS_KEYS: tuple[tuple[str, int], ...] = (("achieved_goal", GOAL_DIM), ("desired_goal", GOAL_DIM), ("observation", OBS_DIM))
INPUT_DIM = sum(n for _, n in OBS_KEYS)


class SafeActor:
    """Deterministic SAC actor ``a = tanh(mu(MLP(obs)))`` rebuilt from tensors.

    Args:
        hidden: list of (weight (out, in), bias (out,)) of the ReLU layers.
        mu: (weight (7, h), bias (7,)) of the action-mean layer.
        source: where the tensors came from (for messages).
    """

    def __init__(self, hidden: list[tuple[torch.Tensor, torch.Tensor]], mu: tuple[torch.Tensor, torch.Tensor],
                 source: str = "", obs_dim: int = OBS_DIM) -> None:
        self.keys = (("achieved_goal", GOAL_DIM), ("desired_goal", GOAL_DIM), ("observation", int(obs_dim)))
        self.input_dim = sum(n for _, n in self.keys)
        layers: list[torch.nn.Module] = []
        for w, b in hidden:
            lin = torch.nn.Linear(w.shape[1], w.shape[0])
            lin.weight.data.copy_(w)
            lin.bias.data.copy_(b)
            layers += [lin, torch.nn.ReLU()]
        out = torch.nn.Linear(mu[0].shape[1], mu[0].shape[0])
        out.weight.data.copy_(mu[0])
        out.bias.data.copy_(mu[1])
        self.latent_pi = torch.nn.Sequential(*layers).eval()
        self.mu = out.eval()
        self.hidden_sizes = [int(w.shape[0]) for w, _ in hidden]
        self.source = source
        for p in list(self.latent_pi.parameters()) + list(self.mu.parameters()):
            p.requires_grad_(False)
        self._np_hidden = [(w.numpy().astype(np.float32), b.numpy().astype(np.float32)) for w, b in hidden]
        self._np_mu = (mu[0].numpy().astype(np.float32), mu[1].numpy().astype(np.float32))

    def flatten(self, obs: Mapping[str, np.ndarray]) -> np.ndarray:
        """The network inputs (23, or 30 with the previous action), float32, in
        CombinedExtractor order."""
        parts = []
        for key, n in self.keys:
            v = np.asarray(obs[key], dtype=np.float32).reshape(-1)
            if v.size != n:
                raise ValueError(f"observation[{key!r}] must have {n} values, got {v.size}")
            parts.append(v)
        return np.concatenate(parts)

    def act(self, obs: Mapping[str, np.ndarray]) -> np.ndarray:
        """Deterministic action in [-1, 1], shape (7,), float32, for one observation dict.

        One observation runs in NumPy float32 (the same arithmetic as the torch layers,
        ~5x less call overhead: this is the 60 Hz control path); batches use torch."""
        h = self.flatten(obs)
        for w, b in self._np_hidden:
            h = np.maximum(w @ h + b, np.float32(0.0))
        return np.tanh(self._np_mu[0] @ h + self._np_mu[1])

    @torch.no_grad()
    def act_batch(self, flat: np.ndarray) -> np.ndarray:
        """Actions (N, 7) for flattened inputs (N, 23)."""
        x = torch.as_tensor(np.asarray(flat, dtype=np.float32))
        return torch.tanh(self.mu(self.latent_pi(x))).numpy()

    __call__ = act

    def describe(self) -> str:
        return f"SAC actor {self.input_dim} -> {self.hidden_sizes} -> {NUM_JOINTS} (ReLU, tanh) from {self.source}"


def load_actor(path: str | Path, obs_dim: int = OBS_DIM) -> SafeActor:
    """Load the deterministic actor from an SB3 SAC ``.zip`` without unpickling.

    ``obs_dim``: size of the ``observation`` entry the model was trained on (17, or 24
    with the previous action; see :func:`model_task_config`)."""
    path = Path(path)
    if not path.is_file():
        raise ModelFormatError(f"model file not found: {path}")
    members = read_model_members(path, ("policy.pth",), ("data",))
    raw = members["policy.pth"]
    data = _parse_data_json(members["data"]) if "data" in members else {}
    state = load_state_dict(path, raw)
    _check_data(path, data)
    hidden, mu = actor_tensors(state, str(path), GOAL_DIM * 2 + obs_dim)
    return SafeActor(hidden, mu, str(path), obs_dim)


def actor_tensors(state: Any, source: str = "model", input_dim: int = INPUT_DIM) -> tuple[list[tuple[torch.Tensor, torch.Tensor]], tuple[torch.Tensor, torch.Tensor]]:
    """Pick and validate the actor tensors of a SAC policy ``state_dict``."""
    if not isinstance(state, Mapping):
        raise ModelFormatError(f"{source}: policy.pth holds {type(state).__name__}, not a state_dict")
    if any(k.startswith("actor.latent_sde") or k == "log_std" for k in state):
        raise ModelFormatError(f"{source}: gSDE actors are not supported (train with use_sde=False)")
    layer_ids = sorted({int(m.group(1)) for k in state if (m := re.fullmatch(r"actor\.latent_pi\.(\d+)\.weight", k))})
    if not layer_ids:
        raise ModelFormatError(f"{source}: no actor.latent_pi.* tensors; not an SB3 SAC policy")
    if layer_ids != list(range(0, 2 * len(layer_ids), 2)):
        raise ModelFormatError(f"{source}: actor.latent_pi layers {layer_ids} are not Linear/activation pairs 0, 2, 4, ...")

    def tensor(key: str, dims: int) -> torch.Tensor:
        t = state.get(key)
        if not isinstance(t, torch.Tensor):
            raise ModelFormatError(f"{source}: missing tensor {key}")
        if t.dim() != dims or not t.is_floating_point():
            raise ModelFormatError(f"{source}: {key} has shape {tuple(t.shape)} ({t.dtype}); expected a {dims}-d float tensor")
        if not torch.isfinite(t).all():
            raise ModelFormatError(f"{source}: {key} holds NaN or inf")
        return t.detach().to(torch.float32)

    hidden, width = [], input_dim
    for i in layer_ids:
        w, b = tensor(f"actor.latent_pi.{i}.weight", 2), tensor(f"actor.latent_pi.{i}.bias", 1)
        if w.shape[1] != width or b.shape[0] != w.shape[0]:
            expected = f"(*, {width})" + (
                f" ({input_dim} = achieved_goal 3 + desired_goal 3 + observation {input_dim - 6})" if i == 0 else "")
            raise ModelFormatError(f"{source}: actor.latent_pi.{i}.weight has shape {tuple(w.shape)}, expected {expected}")
        hidden.append((w, b))
        width = w.shape[0]
    mw, mb = tensor("actor.mu.weight", 2), tensor("actor.mu.bias", 1)
    if tuple(mw.shape) != (NUM_JOINTS, width) or tuple(mb.shape) != (NUM_JOINTS,):
        raise ModelFormatError(f"{source}: actor.mu.weight has shape {tuple(mw.shape)}, expected ({NUM_JOINTS}, {width})")
    return hidden, (mw, mb)


# ---------------------------------------------------------------------- data
def _parse_data_json(raw: bytes) -> dict:
    try:
        data = json.loads(raw.decode("utf-8"))
    except (ValueError, UnicodeDecodeError):
        return {}
    return data if isinstance(data, dict) else {}


def _check_data(path: Path, data: Mapping[str, Any]) -> None:
    """Checks on the plain-JSON fields of ``data`` (SB3 writes readable copies of the
    pickled entries' fields; we only read those strings)."""
    if data.get("use_sde") is True:
        raise ModelFormatError(f"{path}: gSDE actors are not supported (train with use_sde=False)")
    kwargs = data.get("policy_kwargs")
    if isinstance(kwargs, Mapping):
        act = kwargs.get("activation_fn")
        if isinstance(act, str) and "ReLU" not in act:
            raise ModelFormatError(f"{path}: activation {act} is not supported (the actor is rebuilt with ReLU)")
    space = data.get("action_space")
    if isinstance(space, Mapping) and isinstance(space.get("_shape"), list) and space["_shape"] != [NUM_JOINTS]:
        raise ModelFormatError(f"{path}: action space shape {space['_shape']}, expected [{NUM_JOINTS}]")


def model_sim_config(model_path: str | Path):
    """The SimConfig a model was trained with (from the config beside it), or None
    without one — the physics the policy node commands in (rates, torque limits)."""
    configs = _training_configs(model_path)
    return None if configs is None else configs[0]


def model_task_config(model_path: str | Path):
    """(TaskConfig, source): the task settings a model was trained with — velocity scale,
    previous action in the observation — from the TrainConfig saved beside it
    (``<stem>.config.yaml`` or ``config.yaml``; read with ``yaml.safe_load``), else the
    defaults. The observation must be built exactly as in training."""
    from iiwa_rl_sim.config import TaskConfig

    configs = _training_configs(model_path)
    if configs is None:
        return TaskConfig(), "the TaskConfig defaults (no training config beside the model)"
    return configs[1], f"the training config beside {Path(model_path).name}"


def _training_configs(model_path: str | Path):
    """(SimConfig, TaskConfig) of the training config beside a model, or None without
    one; an unusable config is a :class:`ModelFormatError`."""
    from iiwa_rl_policy.model_config import model_configs
    from iiwa_rl_sim.config import ConfigError

    try:
        return model_configs(model_path)
    except ConfigError as exc:
        raise ModelFormatError(f"{model_path}: its training config is unusable: {exc}") from exc
