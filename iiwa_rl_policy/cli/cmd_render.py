"""``iiwa-rl render BAG --out clip.gif|mp4``: a recorded run as a clip, rendered offscreen.

The bag's ``/joint_states`` pose a viewer copy of the arm (:class:`iiwa_rl_sim.render.ArmRenderer`,
PyBullet's TinyRenderer: no GUI, no display), ``/curriculum/goal`` places the goal ball,
coloured by the outcome so far (amber: not reached, green: the EE has been within δ, red: a
safety stop), ``/ee_position`` draws the trail, and a caption gives the sim time, the
episode and the distance. GIF through Pillow, MP4 through imageio's FFmpeg plugin.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from iiwa_rl_policy.cli.common import UserError, decoded_messages, header_stamp
from iiwa_rl_sim.params import ParamSpec, cli_type

FPS = ParamSpec("fps", "float", 15.0, "(0, 60]", "frames/s")
THRESHOLD = ParamSpec("threshold", "float", 0.05, "(0, 1]", "m")
RENDER_TOPICS = ("/joint_states", "/ee_position", "/curriculum/goal", "/sim/safety_stop")
FORMATS = (".gif", ".mp4")


def _decode(path: str):
    import numpy as np

    from iiwa_rl_policy.training import recorded

    stamp = header_stamp
    joints, ee, goals, stops = [], {}, [], []
    for m, msg in decoded_messages(path, RENDER_TOPICS):
        if m.topic == "/joint_states":
            if len(msg.position) == 7:
                joints.append((m.log_time_ns, stamp(msg.header), np.array(msg.position)))
        elif m.topic == "/ee_position":
            ee[round(stamp(msg.header), 9)] = np.array([msg.point.x, msg.point.y, msg.point.z])
        elif m.topic == "/curriculum/goal":
            goals.append(recorded.Goal(m.log_time_ns, np.array([msg.point.x, msg.point.y, msg.point.z])))
        elif msg.data:
            stops.append(recorded.Stop(m.log_time_ns, msg.data))
    return joints, ee, goals, stops


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be WIDTHxHEIGHT in pixels, e.g. 480x360, got {text!r}") from None
    if not (16 <= w <= 4096 and 16 <= h <= 4096):
        raise argparse.ArgumentTypeError(f"each side must be 16..4096 pixels, got {text!r}")
    return w, h


def write_clip(images: list, out: Path, fps: float) -> None:
    """Encode ``images`` ((H, W, 3) uint8) to ``out``: GIF (Pillow) or MP4 (imageio + FFmpeg)."""
    if out.suffix.lower() == ".gif":
        from PIL import Image

        frames = [Image.fromarray(im) for im in images]
        frames[0].save(out, save_all=True, append_images=frames[1:], duration=int(round(1000 / fps)), loop=0,
                       optimize=False)
        return
    try:
        import imageio.v3 as iio
    except ImportError as exc:
        raise UserError(f"--out {out}: MP4 needs imageio with its FFmpeg plugin (pip install imageio "
                        "imageio-ffmpeg; scripts/setup.sh installs them); a .gif needs nothing more") from exc
    iio.imwrite(out, images, fps=fps, codec="libx264", macro_block_size=8, plugin="FFMPEG")


def cmd_render(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from iiwa_rl_policy import bag
    from iiwa_rl_policy.training.recorded import frames_of
    from iiwa_rl_sim.render import ArmRenderer

    out = Path(args.out)
    if out.suffix.lower() not in FORMATS:
        raise UserError(f"--out {args.out}: the clip must end in .gif or .mp4")
    if not out.parent.is_dir():
        raise UserError(f"--out {args.out}: no folder {out.parent}")
    try:
        joints, ee, goals, stops = _decode(args.bag)
    except bag.BagError as exc:
        raise UserError(str(exc)) from exc
    if not joints:
        raise UserError(f"{args.bag}: no /joint_states with 7 positions to render")
    frames = frames_of(joints, ee, goals, stops, args.fps, args.threshold, args.start, args.duration)
    width, height = args.size
    images = []
    with ArmRenderer(width, height, args.threshold) as renderer:
        for f in tqdm(frames, desc="render", unit="frame", disable=len(frames) < 50 or args.no_progress):
            caption = f"t {f.stamp:6.2f} s"
            if f.episode:
                caption += f"   episode {f.episode}"
            if f.distance is not None:
                caption += f"   distance {f.distance * 100:5.1f} cm   {f.outcome}"
            images.append(renderer.frame(f.q, f.goal, f.outcome, f.trail, caption))
    write_clip(images, out, args.fps)
    span = frames[-1].stamp - frames[0].stamp
    print(f"wrote {out}: {len(images)} frames, {width}x{height}, {args.fps:g} fps, {span:.2f} s of sim time, "
          f"{max((f.episode for f in frames), default=0)} episode(s)")
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser("render", help="render a recorded run (iiwa-rl up --record) to a GIF or MP4 clip")
    p.add_argument("bag", metavar="BAG", help="bag directory (or its .mcap file)")
    p.add_argument("--out", required=True, help="clip file: .gif or .mp4")
    p.add_argument("--fps", type=cli_type(FPS), default=15.0, help="frames per second of sim time (default 15)")
    p.add_argument("--size", type=_size, default=(480, 360), metavar="WxH", help="pixels (default 480x360)")
    p.add_argument("--threshold", type=cli_type(THRESHOLD), default=0.05, help="δ of the goal ball, m (default 0.05)")
    p.add_argument("--start", type=float, default=None, help="first sim time to render, s")
    p.add_argument("--duration", type=float, default=None, help="sim time to render, s (default: all)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_render)
