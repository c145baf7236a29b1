"""What the ``iiwa-rl`` subcommand modules share: the numeric options, the one-line
argument parser, JSON output, ``KEY=VALUE`` overrides and the ``--profile/--sim/--task``
options. The bottom of :mod:`iiwa_rl_policy.cli`: it imports no subcommand module."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Sequence

from iiwa_rl_policy.errors import UserError
from iiwa_rl_policy.fileio import json_default
from iiwa_rl_policy.policy_params import BUNDLED_MODEL
from iiwa_rl_sim.params import ParamSpec

#: Numeric options several subcommands share (argparse ``type=cli_type(...)``).
EPISODES = ParamSpec("episodes", "int", 10, "[1, 100000]")
SEED = ParamSpec("seed", "int", 0, "[0, 4294967295]")


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser (and subparsers) whose errors are one line on stderr, exit status 2."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {' '.join(message.split())} (see {self.prog} --help)\n")


def _print_json(obj) -> None:
    print(json.dumps(obj, indent=2, default=json_default))


def _opt(value, fmt: str) -> str:
    return "n/a" if value is None else format(value, fmt)


def print_reach_figures(res, threshold: float, *, success_note: str = "", steps_note: str = "",
                        hold_note: str = "(run on to 500 steps)") -> None:
    """The reach-and-hold lines that ``evaluate`` and ``bag-figures`` share, from an EvalResult."""
    print(f"  success rate             {res.success_rate:.3f}{success_note}")
    if res.dwell_steps > 1:
        print(f"  dwell success            {res.dwell_success_rate:.3f} "
              f"({res.dwell_steps} consecutive steps within {threshold:g} m)")
    print(f"  mean steps to goal       {_opt(res.mean_steps_to_reach, '.1f')} ({steps_note}successful episodes)")
    print(f"  EE speed at first reach  {_opt(res.mean_ee_speed_at_reach, '.2f')} m/s")
    print(f"  hold fraction            {_opt(res.hold_fraction, '.3f')} {hold_note}")
    print(f"  EE speed, settled        {_opt(res.ee_speed_settled, '.3f')} m/s (from 1 s after the first reach; 0 = at rest)")
    print(f"  chatter per joint        {res.chatter_per_joint} (max {res.chatter_max:.3f})")
    print(f"  at velocity cap          {res.frac_at_velocity_cap:.3f} of joint-steps (each joint's own cap)")


def _parse_overrides(items: Sequence[str] | None, flag: str) -> dict:
    """``["key=value", ...]`` -> dict; values are read as YAML scalars/lists."""
    import yaml

    out = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise UserError(f"{flag} expects KEY=VALUE, got {item!r}")
        try:
            out[key.strip()] = yaml.safe_load(value)
        except yaml.YAMLError as exc:
            from iiwa_rl_policy.model_config import yaml_error_text

            raise UserError(f"{flag} {key.strip()}: not a plain YAML value ({yaml_error_text(exc)})") from None
    return out


def _configs(args: argparse.Namespace):
    """Sim and task configs from ``--profile`` (or a training ``--config``) plus
    ``--sim``/``--task`` overrides."""
    from iiwa_rl_sim.config import ConfigError, SimConfig, TaskConfig

    sim_cfg = SimConfig.paper() if args.profile == "paper" else SimConfig()
    task_cfg = TaskConfig.paper() if args.profile == "paper" else TaskConfig()
    if getattr(args, "config", None):
        from iiwa_rl_policy.training.config import TrainConfig

        try:
            train_cfg = TrainConfig.load(args.config)
            sim_cfg, task_cfg = train_cfg.sim_config(), train_cfg.task_config()
        except (OSError, ConfigError) as exc:
            raise UserError(f"--config {args.config}: {exc}") from exc
    try:
        sim_cfg = sim_cfg.replace(**_parse_overrides(args.sim, "--sim"))
        task_cfg = task_cfg.replace(**_parse_overrides(args.task, "--task"))
    except TypeError as exc:
        raise UserError(f"unknown setting: {exc}") from exc
    except ConfigError as exc:
        raise UserError(str(exc)) from exc
    return sim_cfg, task_cfg


def _add_config_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--profile", choices=["default", "paper"], default="default",
                   help="sim/task preset: measured defaults or the paper's choices")
    p.add_argument("--config", metavar="YAML", default=None,
                   help="take sim and task from a training config instead (e.g. config/train/smooth.yaml)")
    p.add_argument("--sim", action="append", metavar="KEY=VALUE",
                   help="override a SimConfig field, e.g. --sim joint_damping=0.5 (repeatable)")
    p.add_argument("--task", action="append", metavar="KEY=VALUE",
                   help="override a TaskConfig field, e.g. --task velocity_scale=1.0 (repeatable)")


DEFAULT_MODEL = Path(BUNDLED_MODEL)


def default_model() -> Path | None:
    """The bundled model (:func:`iiwa_rl_sim.paths.bundled_model`: the checkout's or the
    install's, whatever the working directory), if it is there (``iiwa-rl up``'s policy,
    ``iiwa-rl bag-figures``' physics)."""
    from iiwa_rl_sim.paths import bundled_model

    return bundled_model()


def decoded_messages(path: str, topics: Sequence[str]):
    """``(bag message, decoded ROS message)`` of ``topics`` in a bag, in log-time order (rclpy
    decodes; one message class per type). Raises :class:`iiwa_rl_policy.bag.BagError`."""
    from rclpy.serialization import deserialize_message

    from iiwa_rl_policy import bag
    from iiwa_rl_policy.bag.ros import message_class

    classes: dict = {}
    for m in bag.read_messages(path, topics):
        cls = classes.get(m.type) or classes.setdefault(m.type, message_class(m.type))
        yield m, deserialize_message(m.data, cls)


def header_stamp(header) -> float:
    """A ROS header's stamp in seconds."""
    return header.stamp.sec + header.stamp.nanosec * 1e-9
