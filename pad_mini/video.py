"""Videos of rollouts: goal frame beside the live frame (as OGBench's evaluation shows them)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .layout import FPS


def side_by_side(goal_frame: np.ndarray, frame: np.ndarray) -> np.ndarray:
    """(h, w, 3) goal and live frames -> (h, 2w, 3), goal on the left."""
    return np.concatenate([goal_frame, frame], axis=1)


def _mediapy():
    """mediapy, pointed at imageio-ffmpeg's bundled ffmpeg (no system package needed)."""
    import imageio_ffmpeg
    import mediapy

    mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())
    return mediapy


def write_mp4(path, frames, fps: int = FPS) -> Path:
    """Write frames (T, h, w, 3) uint8 to an H.264 mp4 (yuv420p, plays everywhere) with mediapy."""
    mediapy = _mediapy()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    mediapy.write_video(path, np.asarray(frames), fps=fps)
    return path


def read_mp4(path) -> np.ndarray:
    """Read an mp4 back as (T, h, w, 3) uint8 (with imageio-ffmpeg's reader: mediapy's cannot
    parse the header of the bundled ffmpeg 9)."""
    import imageio_ffmpeg

    gen = imageio_ffmpeg.read_frames(str(path))
    meta = next(gen)
    w, h = meta["size"]
    return np.stack([np.frombuffer(f, np.uint8).reshape(h, w, 3) for f in gen])


def show(frames_or_path, fps: int = FPS, width: int = 480, title: str | None = None) -> None:
    """Show a video inline in a notebook (frames or an mp4 path), with ``title`` above it."""
    mediapy = _mediapy()
    frames = read_mp4(frames_or_path) if isinstance(frames_or_path, (str, Path)) else frames_or_path
    mediapy.show_video(frames, fps=fps, width=width, title=title)


def show_row(videos: dict, fps: int = FPS, width: int = 360) -> None:
    """Several videos side by side in a notebook, each under its title (title -> frames or mp4 path)."""
    mediapy = _mediapy()
    mediapy.show_videos({k: read_mp4(v) if isinstance(v, (str, Path)) else v for k, v in videos.items()},
                        fps=fps, width=width)
