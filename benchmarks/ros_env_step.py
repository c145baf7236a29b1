"""Env steps/s over ROS 2 (RosReachEnv, lock-step sim_node) vs in-process (IiwaReachEnv),
and SAC+HER training wall-clock for a fixed number of steps through each; the ROS side as
``iiwa-rl train --transport ros`` runs it: a curriculum_node child draws every goal.

    .venv/bin/python benchmarks/ros_env_step.py [--steps 3000] [--train-steps 1500]

Prints figures; not a test.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from iiwa_rl_policy.training.ros_env import RosReachEnv  # noqa: E402
from iiwa_rl_policy.training.ros_node_params import curriculum_node_params  # noqa: E402
from iiwa_rl_sim.config import SimConfig, TaskConfig  # noqa: E402
from iiwa_rl_sim.env import IiwaReachEnv  # noqa: E402


def steps_per_second(env, steps: int) -> float:
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, size=(steps, 7)).astype(np.float32)
    env.reset(seed=0)
    for a in actions[:100]:  # warm-up
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    start = time.perf_counter()
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    return steps / (time.perf_counter() - start)


def train_seconds(env, steps: int) -> float:
    from stable_baselines3 import SAC, HerReplayBuffer

    model = SAC("MultiInputPolicy", env, replay_buffer_class=HerReplayBuffer,
                replay_buffer_kwargs=dict(n_sampled_goal=4, goal_selection_strategy="future"),
                learning_starts=min(100, steps // 2), batch_size=256, buffer_size=50_000, seed=0, device="cpu")
    start = time.perf_counter()
    model.learn(steps)
    return time.perf_counter() - start


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--train-steps", type=int, default=1000, help="0 skips the training comparison")
    ap.add_argument("--repeats", type=int, default=2, help="training runs per transport, alternating; the fastest counts")
    args = ap.parse_args()
    local = IiwaReachEnv()
    quiet = RosReachEnv(publish_topics=False)
    try:
        c = steps_per_second(quiet, args.steps)
    finally:
        quiet.close()
    def with_node(task: TaskConfig = TaskConfig()) -> RosReachEnv:
        return RosReachEnv(task_config=task, start_curriculum=curriculum_node_params(SimConfig(), task, 0, 1))

    ros = with_node()
    try:
        a = steps_per_second(local, args.steps)
        b = steps_per_second(ros, args.steps)
        print(f"env steps/s   in-process {a:9.0f}   over ROS (lock-step, curriculum node) {b:7.0f}   "
              f"ratio in-process/ROS {a / b:.1f}x   ({1e3 / b:.3f} ms per ROS step)")
        print(f"              over ROS without /joint_states, /ee_position, /clock per step {c:7.0f} "
              f"({1e3 / c:.3f} ms per step)")
        if args.train_steps:
            import torch

            torch.set_num_threads(1)
            # 50-step episodes so HER can sample after learning_starts=100 (updates on 90 % of the steps)
            short = TaskConfig(max_episode_steps=50)
            local_t, ros_t = IiwaReachEnv(task_config=short), with_node(short)
            ta, tb = float("inf"), float("inf")
            try:
                for _ in range(args.repeats):  # alternate, so a load change hits both
                    ta = min(ta, train_seconds(local_t, args.train_steps))
                    tb = min(tb, train_seconds(ros_t, args.train_steps))
            finally:
                local_t.close(), ros_t.close()
            print(f"SAC+HER {args.train_steps} steps   in-process {ta:.1f} s   over ROS {tb:.1f} s   "
                  f"ratio ROS/in-process {tb / ta:.2f}x (target <= 1.25x)")
    finally:
        local.close()
        ros.close()


if __name__ == "__main__":
    main()
