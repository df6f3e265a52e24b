"""Record episodes of an ``rgb_array`` environment to a GIF (Pillow) or an MP4 (imageio-ffmpeg).

Files are written atomically: to a temporary file in the destination folder, then moved over
the destination with :func:`os.replace`, so a reader never sees a half-written file.
"""

from __future__ import annotations

import contextlib
import itertools
import math
import os
import uuid
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from PIL import Image

__all__ = ["MAX_GIF_FPS", "Policy", "frames_to_file", "record_episode"]

#: GIF frame delays are whole hundredths of a second and viewers slow down delays under
#: 2/100 s, so a GIF plays at most 50 frames per second.
MAX_GIF_FPS = 50.0
#: step limit of :func:`record_episode` when neither ``max_steps`` nor the env's spec gives one
DEFAULT_MAX_STEPS = 10_000
_SUFFIXES = (".gif", ".mp4")


class Policy(Protocol):
    """Anything with a Stable-Baselines3 style ``predict``."""

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[Any, Any]: ...


def _check_frames(frames: Sequence[np.ndarray]) -> list[np.ndarray]:
    """Frames as a list of ``(h, w, 3)`` uint8 arrays of one size; raises ValueError if not."""
    out = []
    for i, f in enumerate(frames):
        a = np.asarray(f)
        if a.ndim != 3 or a.shape[2] not in (3, 4):
            raise ValueError(f"frame {i} has shape {a.shape}, expected (height, width, 3)")
        if out and a.shape[:2] != out[0].shape[:2]:
            raise ValueError(f"frame {i} is {a.shape[:2]}, frame 0 is {out[0].shape[:2]}")
        out.append(np.ascontiguousarray(a[..., :3], dtype=np.uint8))
    if not out:
        raise ValueError("no frames to write")
    return out


def _gif_durations(n: int, fps: float) -> list[int]:
    """Per-frame GIF delays (ms, multiples of 10) whose running sum follows ``i / fps``."""
    bounds = [round(i * 100.0 / fps) for i in range(n + 1)]
    return [10 * (b1 - b0) for b0, b1 in itertools.pairwise(bounds)]


def _write_gif(frames: list[np.ndarray], tmp: str, fps: float) -> None:
    if fps > MAX_GIF_FPS:
        raise ValueError(f"a GIF plays at most {MAX_GIF_FPS:g} fps, asked for {fps:g}")
    images = [Image.fromarray(f, "RGB") for f in frames]
    images[0].save(
        tmp,
        format="GIF",
        save_all=True,
        append_images=images[1:],
        duration=_gif_durations(len(images), fps),
        loop=0,
        disposal=1,
    )


def _write_mp4(frames: list[np.ndarray], tmp: str, fps: float) -> None:
    try:
        import imageio_ffmpeg
    except ImportError as exc:
        raise RuntimeError(
            "writing MP4 needs imageio-ffmpeg: install it with `pip install imageio-ffmpeg` "
            "(or write a .gif)"
        ) from exc
    h, w = frames[0].shape[:2]
    ph, pw = h + h % 2, w + w % 2  # yuv420p needs even sizes: pad by one pixel if odd
    writer = imageio_ffmpeg.write_frames(
        tmp,
        (pw, ph),
        fps=fps,
        codec="libx264",
        pix_fmt_out="yuv420p",
        quality=7,
        macro_block_size=1,
        output_params=["-f", "mp4"],
        ffmpeg_log_level="error",
    )
    writer.send(None)  # start ffmpeg
    try:
        for f in frames:
            if (ph, pw) != (h, w):
                f = np.pad(f, ((0, ph - h), (0, pw - w), (0, 0)), mode="edge")
            writer.send(np.ascontiguousarray(f))
    finally:
        writer.close()


def frames_to_file(frames: Sequence[np.ndarray], path: str | os.PathLike[str], fps: float) -> Path:
    """Write RGB frames to ``path`` as a GIF or an MP4, chosen by the suffix.

    Args:
        frames: ``(height, width, 3)`` uint8 arrays, all the same size (an alpha channel is
            dropped).
        path: destination ending in ``.gif`` or ``.mp4``; its folder is created if missing.
        fps: playback rate (frames per second); a GIF allows at most 50. GIF delays are
            whole hundredths of a second, spread so the total duration is ``len(frames) / fps``;
            identical consecutive frames are merged by the GIF encoder (their delays add up).

    Returns:
        The destination path.

    Raises:
        ValueError: unknown suffix, no frames, frames of different sizes, or a bad fps.
        RuntimeError: MP4 asked for without imageio-ffmpeg installed.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in _SUFFIXES:
        raise ValueError(f"unknown video suffix {path.suffix!r}; use one of {_SUFFIXES}")
    if not (math.isfinite(fps) and fps > 0.0):
        raise ValueError(f"fps must be positive, got {fps}")
    checked = _check_frames(frames)
    path.parent.mkdir(parents=True, exist_ok=True)
    # a hidden sibling with the same suffix (the writers pick the format from it)
    tmp = str(path.with_name(f".{path.stem}.{uuid.uuid4().hex[:12]}.tmp{suffix}"))
    try:
        if suffix == ".gif":
            _write_gif(checked, tmp, float(fps))
        else:
            _write_mp4(checked, tmp, float(fps))
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return path


def _frame(env: Any) -> np.ndarray:
    frame = env.render()
    if not isinstance(frame, np.ndarray):
        raise TypeError(
            f"env.render() returned {type(frame).__name__}; create the env with "
            "render_mode='rgb_array'"
        )
    return frame


def record_episode(
    env: Any,
    policy: Policy | None = None,
    path: str | os.PathLike[str] = "episode.gif",
    fps: float | None = None,
    max_steps: int | None = None,
    seed: int | None = None,
) -> Path:
    """Run one episode of ``env`` and write its frames to ``path`` (``.gif`` or ``.mp4``).

    Args:
        env: a Gymnasium env made with ``render_mode="rgb_array"``; it is reset, not closed.
        policy: an object with SB3-style ``predict(obs, state=None, episode_start=None,
            deterministic=True) -> (action, state)``; None samples random actions from
            ``env.action_space`` (seeded with ``seed``).
        path: destination file.
        fps: playback rate of the file (frames per second). The env renders one frame per step
            at ``env.metadata["render_fps"]`` (real time); every k-th frame is kept, with
            ``k = round(render_fps / fps)``, so the file plays in real time when render_fps is a
            multiple of fps. None: the render_fps itself (30 if the env declares none), capped at
            50 for a GIF (then k frames are skipped as needed).
        max_steps: at most this many steps (default: the env spec's ``max_episode_steps``,
            else 10,000); the episode also ends when the env terminates or truncates.
        seed: passed to ``env.reset`` and used to seed the random actions.

    Returns:
        The path written. The frames are the reset frame and then the k-th, 2k-th, ... step.
    """
    path = Path(path)
    render_fps = float(getattr(env, "metadata", {}).get("render_fps") or 30.0)
    if fps is None:
        k = 1
        out_fps = render_fps
        if path.suffix.lower() == ".gif" and render_fps > MAX_GIF_FPS:
            k = math.ceil(render_fps / MAX_GIF_FPS)
            out_fps = render_fps / k
    else:
        if not (math.isfinite(fps) and fps > 0.0):
            raise ValueError(f"fps must be positive, got {fps}")
        k = max(1, round(render_fps / fps))
        out_fps = float(fps)
    if max_steps is None:
        spec = getattr(env, "spec", None)
        max_steps = getattr(spec, "max_episode_steps", None) or DEFAULT_MAX_STEPS

    obs, _ = env.reset(seed=seed)
    if policy is None and seed is not None:
        env.action_space.seed(seed)
    frames = [_frame(env)]
    state = None
    episode_start = np.ones((1,), dtype=bool)
    for step in range(1, max_steps + 1):
        if policy is None:
            action = env.action_space.sample()
        else:
            action, state = policy.predict(
                obs, state=state, episode_start=episode_start, deterministic=True
            )
            episode_start = np.zeros((1,), dtype=bool)
        obs, _, terminated, truncated, _ = env.step(action)
        if step % k == 0:
            frames.append(_frame(env))
        if terminated or truncated:
            break
    return frames_to_file(frames, path, out_fps)
