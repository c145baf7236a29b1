"""``iiwa-rl``: the command-line entry point (subcommands).

Each subcommand is a small function that parses its arguments, calls the pure core and
prints; errors the user can fix end with a one-line message and exit status 2. Numeric
options are checked while parsing against a :class:`~iiwa_rl_sim.params.ParamSpec`
(``--episodes nan`` -> ``iiwa-rl up: error: argument --episodes: must be an integer in
[1, 100000], got 'nan'``), and argparse's own errors are one line too.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from typing import Sequence

from iiwa_rl_policy.threads import one_thread_default

# one thread unless the user's environment says otherwise, before anything imports torch (the
# nodes `up` starts inherit it)
one_thread_default()

from iiwa_rl_policy.cli.common import OneLineParser, UserError  # noqa: E402


# ---------------------------------------------------------------------- parser
def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="iiwa-rl", description="Train, evaluate and run the KUKA iiwa reaching stack."
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    for module in COMMAND_MODULES:
        importlib.import_module(module).register(sub)
    return parser


#: Modules that add subcommands: each has ``register(subparsers) -> None`` and must keep
#: its heavy imports (torch, rclpy, ...) inside the command functions, so ``--help`` and
#: the light commands stay fast.
COMMAND_MODULES: list[str] = ["iiwa_rl_policy.cli.cmd_env", "iiwa_rl_policy.cli.cmd_train", "iiwa_rl_policy.cli.cmd_bag",
                             "iiwa_rl_policy.cli.cmd_up", "iiwa_rl_policy.cli.cmd_study",
                             "iiwa_rl_policy.cli.cmd_render"]


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except UserError as exc:
        print(f"iiwa-rl {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"iiwa-rl {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into e.g. `head`
        sys.stderr.close()
        return 0


if __name__ == "__main__":
    sys.exit(main())
