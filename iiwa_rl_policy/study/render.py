"""Fig. 3's frames: the task at reset, mid-reach and success, rendered headless.

One Stage-3 episode of a best model of the study (or, without one, of the scripted
reacher, :class:`~iiwa_rl_policy.scripted.ScriptedReacher`) is run to its first touch;
the joint angles of every step are kept, and three of them are drawn afterwards with
PyBullet's TinyRenderer (:func:`side_view`), the goal as a red sphere of the
success radius. Heavy imports (PyBullet, torch) happen inside the functions.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from iiwa_rl_policy.study.run_records import RunRecord


@dataclass
class TaskFrames:
    """Three rendered moments of one episode."""

    images: list[np.ndarray]  # (H, W, 3) uint8 each: reset, mid-reach, success (or closest approach)
    steps: list[int]  # policy steps at each image
    distances: list[float]  # EE–goal distance at each image, m
    threshold: float  # success radius, m
    reached: bool  # whether the episode touched the goal
    policy: str  # what drove the arm
    goal: list[float] = field(default_factory=list)  # m
    episode_seed: int = 0


def side_view(client_id: int, goal: np.ndarray, width: int = 640, height: int = 480) -> np.ndarray:
    """RGB (height, width, 3) uint8 from the side of the arm that the goal is on (so the
    arm does not hide it), TinyRenderer (headless)."""
    import pybullet as p

    yaw = 15.0 if goal[1] <= 0 else 165.0  # deg: camera on the -y side for goals at y <= 0
    view = p.computeViewMatrixFromYawPitchRoll([0.3, 0.0, 0.45], 1.3, yaw, -20.0, 0.0, 2, physicsClientId=client_id)
    proj = p.computeProjectionMatrixFOV(50.0, width / height, 0.05, 10.0, physicsClientId=client_id)
    _, _, rgba, _, _ = p.getCameraImage(width, height, view, proj, renderer=p.ER_TINY_RENDERER,
                                        physicsClientId=client_id)
    return np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3].copy()


def choose_model(runs: dict[str, list[RunRecord]], prefer: list[str]) -> RunRecord | None:
    """The complete run with a ``best_model.zip`` to film: from the first group of ``prefer``
    (then the others, in order) that has one, the run with the best evaluation (ties: the
    lowest seed)."""
    for name in list(prefer) + [n for n in runs if n not in prefer]:
        cands = [r for r in runs.get(name, []) if r.complete and r.best_model]
        if cands:
            return max(cands, key=lambda r: (r.best_success or 0.0, -r.seed))
    return None


def render_task(model: Path | None = None, episode_seed: int = 0, tries: int = 10) -> TaskFrames:
    """Run episodes (seeds ``episode_seed``, ``episode_seed + 1``, ...) until one touches
    the goal (at most ``tries``; else the last one's closest approach) and render it.

    Args:
        model: a ``best_model.zip`` (with its config beside it); None: the scripted reacher.
    """
    import pybullet as p

    from iiwa_rl_sim.config import SimConfig, TaskConfig
    from iiwa_rl_sim.env import IiwaReachEnv

    closer = None
    if model is not None:
        import torch

        from iiwa_rl_policy.training.models import evaluation_policy

        torch.set_num_threads(1)
        policy, cfg = evaluation_policy(Path(model))
        sim_cfg, task_cfg = cfg.sim_config(), cfg.task_config()
        what = f"best model {model} ({cfg.algo}, profile {cfg.profile}, seed {cfg.seed})"
    else:
        from iiwa_rl_policy.scripted import ScriptedReacher

        sim_cfg, task_cfg = SimConfig(), TaskConfig()
        reacher = ScriptedReacher(sim_cfg, task_cfg.velocity_scale)
        policy, closer = reacher.act, reacher.close
        what = "scripted reacher (IK + computed-torque PD; no trained model in the study)"
    env = IiwaReachEnv(sim_cfg, task_cfg, stage=3, terminate_on_success=False, render_mode="rgb_array")
    try:
        thr = task_cfg.distance_threshold
        for k in range(tries):
            obs, _ = env.reset(seed=episode_seed + k)
            qs, dists = [env.sim.joint_state()[0].copy()], [float(np.linalg.norm(env.sim.ee_position() - env.goal))]
            for _ in range(env.max_episode_steps):
                obs, _, _, _, info = env.step(np.asarray(policy(obs), dtype=np.float64))
                qs.append(env.sim.joint_state()[0].copy())
                dists.append(float(info["distance"]))
                if info["distance"] <= thr:
                    break
            reached = dists[-1] <= thr
            if reached:
                break
        end = len(dists) - 1 if reached else int(np.argmin(dists))
        picks = [0, max(1, end // 2) if end >= 2 else end, end]
        goal = env.goal.copy()
        marker = env.sim.add_goal_marker(goal, thr)
        p.changeVisualShape(marker, -1, rgbaColor=[0.9, 0.1, 0.1, 0.7], physicsClientId=env.sim.client_id)
        images = []
        for i in picks:
            env.sim.reset(q=qs[i])  # a pose to draw; dynamics no longer matter
            images.append(side_view(env.sim.client_id, goal))
        return TaskFrames(images, picks, [dists[i] for i in picks], thr, reached, what,
                          [float(x) for x in goal], episode_seed + k)
    finally:
        env.close()
        if closer:
            closer()


__all__ = ["TaskFrames", "choose_model", "render_task"]
