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

Untrusted files are refused before they cost memory or run code (:func:`open_model_zip`,
:func:`read_model_members`), each with one line naming what was refused:

* **size cap**: a member is read only if the zip directory says it inflates to at most
  :data:`MAX_MEMBER_BYTES` (128 MiB; the bundled model's ``policy.pth`` is 1.5 MB, a
  [1024, 1024, 1024] SAC policy about 42 MB), checked for every member to be read before
  any is read; the read itself inflates a megabyte at a time and stops at the declared
  size (data beyond it is never inflated), so a zip bomb costs neither time nor memory;
* a truncated or corrupt zip (no end record, a directory that is not the file's own, a
  bad local header, a CRC-32 mismatch, a damaged deflate stream) is said to be one;
* ``policy.pth`` must be torch's zip archive with stored (uncompressed) records, as
  ``torch.save`` writes it: a raw pickle is refused unread;
* a pickle that asks for any global beyond tensors and plain containers is refused by
  ``weights_only``, and the message names the global (never an unsafe retry).
"""

from __future__ import annotations

import io
import json
import pickletools
import re
import warnings
import zipfile
import zlib
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import torch

from iiwa_rl_sim.config import NUM_JOINTS
from iiwa_rl_sim.observation import GOAL_DIM, OBS_DIM

#: CombinedExtractor order (gymnasium.spaces.Dict sorts its keys) and sizes.
OBS_KEYS: tuple[tuple[str, int], ...] = (("achieved_goal", GOAL_DIM), ("desired_goal", GOAL_DIM), ("observation", OBS_DIM))
INPUT_DIM = sum(n for _, n in OBS_KEYS)


#: Largest uncompressed size, bytes, of one zip member the loaders read (see the module docstring).
MAX_MEMBER_BYTES = 128 * 2**20

#: Largest sum of the uncompressed sizes of all members, bytes, for loaders that read every
#: member (SB3's own, for DDPG models in ``iiwa-rl evaluate``).
MAX_ZIP_BYTES = 512 * 2**20

_LOCAL_HEADER = b"PK\x03\x04"
_END_RECORD = b"PK\x05\x06"
#: zipfile's compression methods (stored, deflate, bzip2, lzma).
_METHODS = {zipfile.ZIP_STORED: "stored", zipfile.ZIP_DEFLATED: "deflate", zipfile.ZIP_BZIP2: "bzip2",
            zipfile.ZIP_LZMA: "lzma"}


class ModelFormatError(ValueError):
    """The file is not an SB3 SAC model of the expected architecture (or is refused)."""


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
    state = _load_state_dict(path, raw)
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


# ---------------------------------------------------------------------- the zip
def open_model_zip(path: str | Path, whole: bool = False) -> zipfile.ZipFile:
    """Open a model zip after checking that its directory is sound; reads no member.

    Refused (:class:`ModelFormatError`, one line): not a zip; a truncated or corrupt one
    (no end record, or one that is not at the end of the file, or a directory that does
    not start at the file's first byte: what is left when a copy is cut short after an
    inner ``.pth`` archive). With ``whole``, also a zip whose members inflate to more
    than :data:`MAX_ZIP_BYTES` together or any one to more than :data:`MAX_MEMBER_BYTES`
    (for loaders that read every member).
    """
    path = Path(path)
    try:
        with open(path, "rb") as f:
            head = f.read(4)
        zf = zipfile.ZipFile(path)
    except OSError as exc:
        raise ModelFormatError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    except (zipfile.BadZipFile, ValueError, EOFError) as exc:
        if head != _LOCAL_HEADER:
            raise ModelFormatError(f"{path}: not a zip file; expected a Stable-Baselines3 .zip") from None
        raise ModelFormatError(f"{path}: truncated or corrupt zip: no intact end-of-central-directory record "
                               "(was the copy cut short?)") from None
    try:
        infos = zf.infolist()
        with open(path, "rb") as f:
            f.seek(0, 2)
            size = f.tell()
            tail = len(zf.comment) + 22
            f.seek(max(0, size - tail))
            end = f.read(4)
        if end != _END_RECORD or (infos and min(zi.header_offset for zi in infos) != 0):
            raise ModelFormatError(f"{path}: truncated or corrupt zip: its central directory does not span the "
                                   "file (was the copy cut short?)")
        if whole:
            total = sum(zi.file_size for zi in infos)
            for zi in infos:
                _check_member_size(path, zi)
            if total > MAX_ZIP_BYTES:
                raise ModelFormatError(f"{path}: its members would inflate to {total} bytes together, over the "
                                       f"{_mib(MAX_ZIP_BYTES)} cap on a model zip; refused without reading them")
    except BaseException:
        zf.close()
        raise
    return zf


def read_model_members(path: str | Path, required: tuple[str, ...], optional: tuple[str, ...] = ()) -> dict[str, bytes]:
    """The bytes of some members of a model zip, read only after the directory says each
    inflates to at most :data:`MAX_MEMBER_BYTES` (checked for all of them before any is
    read); ``optional`` members that are absent are left out.

    Raises:
        ModelFormatError: see :func:`open_model_zip`; a required member missing; a member
            over the cap, encrypted or compressed with an unknown method; a CRC-32
            mismatch or a damaged member (the file is corrupt).
    """
    path = Path(path)
    with open_model_zip(path) as zf:
        names = set(zf.namelist())
        for name in required:
            if name not in names:
                raise ModelFormatError(f"{path}: no {name} inside; not a Stable-Baselines3 model zip")
        infos = [zf.getinfo(n) for n in (*required, *optional) if n in names]
        for zi in infos:  # every check before any read
            _check_member_size(path, zi)
            if zi.flag_bits & 0x1:
                raise ModelFormatError(f"{path}: {zi.filename} is encrypted; refused")
            if zi.compress_type not in _METHODS:
                raise ModelFormatError(f"{path}: {zi.filename} uses compression method {zi.compress_type}, "
                                       f"not one of {sorted(_METHODS.values())}; refused")
        out = {}
        for zi in infos:
            try:
                raw = _read_bounded(zf, zi)
            except zipfile.BadZipFile as exc:
                what = "fails its CRC-32 check" if "CRC" in str(exc) else f"cannot be read ({_one_line(exc)})"
                raise ModelFormatError(f"{path}: corrupt zip: {zi.filename} {what}; the file is damaged") from None
            except (zlib.error, EOFError, OSError, ValueError, NotImplementedError) as exc:
                raise ModelFormatError(f"{path}: corrupt zip: {zi.filename} cannot be inflated "
                                       f"({type(exc).__name__}: {_one_line(exc)}); the file is damaged") from None
            out[zi.filename] = raw
    return out


def _read_bounded(zf: zipfile.ZipFile, zi: zipfile.ZipInfo, chunk: int = 1 << 20) -> bytes:
    """A member's bytes, inflated ``chunk`` at a time up to its declared size (zipfile
    stops there and checks the CRC-32; what lies beyond is never inflated), so memory
    stays at the declared size plus one chunk whatever the data holds."""
    out = bytearray()
    with zf.open(zi) as f:
        while len(out) <= zi.file_size:
            part = f.read(min(chunk, zi.file_size + 1 - len(out)))
            if not part:
                break
            out += part
    return bytes(out)


def _check_member_size(path: Path, zi: zipfile.ZipInfo) -> None:
    if zi.file_size > MAX_MEMBER_BYTES:
        raise ModelFormatError(f"{path}: {zi.filename} would inflate to {zi.file_size} bytes, over the "
                               f"{_mib(MAX_MEMBER_BYTES)} cap on a model member (a zip bomb?); refused without reading it")


def _mib(n: int) -> str:
    return f"{n / 2**20:g} MiB"


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


# ---------------------------------------------------------------------- policy.pth
def _load_state_dict(path: Path, raw: bytes) -> Any:
    """``torch.load(weights_only=True)`` of ``policy.pth``'s bytes, after checking it is
    torch's zip archive of stored records; every refusal is one line naming the problem."""
    if raw[:4] != _LOCAL_HEADER:
        kind = "a raw pickle" if raw[:1] == b"\x80" else "not a torch archive"
        raise ModelFormatError(f"{path}: policy.pth is {kind}, not the zip archive torch.save writes; refused "
                               "unread (only tensors in torch's zip format are loaded)")
    try:
        with zipfile.ZipFile(io.BytesIO(raw)) as inner:
            packed = [zi.filename for zi in inner.infolist() if zi.compress_type != zipfile.ZIP_STORED]
            pickles = [zi.filename for zi in inner.infolist() if zi.filename.endswith("data.pkl")]
            pickle_bytes = inner.read(pickles[0]) if pickles and not packed else b""
    except (zipfile.BadZipFile, ValueError, EOFError, zlib.error) as exc:
        raise ModelFormatError(f"{path}: policy.pth is a truncated or corrupt torch archive ({_one_line(exc)})") from None
    if packed:
        raise ModelFormatError(f"{path}: policy.pth holds compressed records ({packed[0]}), which torch.save never "
                               "writes; refused")
    try:
        with warnings.catch_warnings():  # e.g. "Detected pickle protocol 4": a second stderr line
            warnings.simplefilter("ignore")
            return torch.load(io.BytesIO(raw), map_location="cpu", weights_only=True)
    except Exception as exc:  # a weights-only refusal or corruption
        glob = _refused_global(exc, pickle_bytes)
        if glob is not None:
            raise ModelFormatError(f"{path}: policy.pth refused: its pickle asks for the Python global {glob}; only "
                                   "tensors and plain containers are ever loaded (weights only)") from None
        raise ModelFormatError(f"{path}: policy.pth is not a plain tensor state_dict ({_torch_reason(exc)})") from None


def _refused_global(exc: Exception, pickle_bytes: bytes) -> str | None:
    """The global a weights-only load refused, as ``module.name``: torch's message names
    it (a builtin by its bare name, which the pickle's own reference completes); without
    one, the first global in the pickle that is neither torch's nor an OrderedDict."""
    found = _pickle_globals(pickle_bytes)
    m = re.search(r"GLOBAL ([A-Za-z_][\w.]*\w)", str(exc))
    if m:
        named = m.group(1)
        return next((g for g in found if g.endswith("." + named)), named) if "." not in named else named
    return next((g for g in found if not (g.startswith("torch.") or g == "collections.OrderedDict")), None)


def _pickle_globals(pickle_bytes: bytes) -> list[str]:
    """``module.name`` of each GLOBAL / STACK_GLOBAL in a pickle, read with pickletools
    (opcodes only: nothing is built or called)."""
    out: list[str] = []
    strings: list[str] = []
    try:
        for op, arg, _ in pickletools.genops(pickle_bytes):
            if op.name == "GLOBAL":  # protocol <= 2 writes Python 2 names: __builtin__ is builtins
                module, _, name = str(arg).partition(" ")
                out.append(f"{'builtins' if module == '__builtin__' else module}.{name}")
            elif op.name == "STACK_GLOBAL" and len(strings) >= 2:
                out.append(f"{strings[-2]}.{strings[-1]}")
            elif isinstance(arg, str):
                strings.append(arg)
    except Exception:  # a damaged pickle: what was read so far
        pass
    return out


def _torch_reason(exc: Exception) -> str:
    """torch's reason in one line, without its advice (which suggests an unsafe load)."""
    text = _one_line(exc)
    m = re.search(r"WeightsUnpickler error: (.+?)(?: Check the documentation|$)", text)
    if m:
        return m.group(1).rstrip(". ")
    kept = [s for s in re.split(r"(?<=\.) ", text)
            if not re.search(r"weights_only|Weights only load failed|documentation|trust", s)]
    return (" ".join(kept) or type(exc).__name__).rstrip(". ")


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
    from iiwa_rl_policy.model_config import model_configs
    from iiwa_rl_sim.config import ConfigError

    try:
        configs = model_configs(model_path)
    except ConfigError as exc:
        raise ModelFormatError(f"{model_path}: its training config is unusable: {exc}") from exc
    return None if configs is None else configs[0]


def model_task_config(model_path: str | Path):
    """(TaskConfig, source): the task settings a model was trained with — velocity scale,
    previous action in the observation — from the TrainConfig saved beside it
    (``<stem>.config.yaml`` or ``config.yaml``; read with ``yaml.safe_load``), else the
    defaults. The observation must be built exactly as in training."""
    from iiwa_rl_policy.model_config import model_configs
    from iiwa_rl_sim.config import ConfigError, TaskConfig

    try:
        configs = model_configs(model_path)
    except ConfigError as exc:
        raise ModelFormatError(f"{model_path}: its training config is unusable: {exc}") from exc
    if configs is None:
        return TaskConfig(), "the TaskConfig defaults (no training config beside the model)"
    return configs[1], f"the training config beside {Path(model_path).name}"
