"""Rendering and recording: pixel positions, colours, determinism, GIF/MP4 files."""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import pytest
from PIL import Image

from uavbuoy_gym.envs.recording import _gif_durations, frames_to_file, record_episode
from uavbuoy_gym.envs.rendering import (
    BUOY_COLOUR,
    GAUGE_BACKGROUND,
    GAUGE_GREEN,
    GAUGE_ORANGE,
    GAUGE_RED,
    HumanWindow,
    Renderer,
    RenderState,
    gauge_colour,
)
from uavbuoy_gym.sea import Sea, WaveComponent, pack_sea, surface_elevation

G = 9.81
H = 10.0
X_B = 25.0


def _state(**kw: Any) -> RenderState:
    base: dict[str, Any] = dict(
        t=0.0, x_b=X_B, z_b=H, alpha=math.radians(40.0), theta_u=0.0, thrust=20.0,
        tension=15.0, cable_length=7.0, buoy_length=0.8, buoy_height=0.25, buoy_pitch=0.0,
        waves=np.zeros((0, 6)), mean_level=H, v_buoy=1.0, v_ref=1.0,
    )
    base.update(kw)
    return RenderState(**base)


def _waves(amplitude: float, period: float, phase: float) -> np.ndarray:
    return pack_sea(Sea((WaveComponent(amplitude, period, 1, phase),)), G, 0.0)


@pytest.fixture(scope="module")
def renderer() -> Renderer:
    return Renderer()


def _px(frame: np.ndarray, col: float, row: float) -> tuple[int, int, int]:
    r, g, b = frame[int(row), int(col)]
    return int(r), int(g), int(b)


def _is_water(rgb: np.ndarray) -> np.ndarray:
    """Water pixels: blue, dark red channel (sky has R >= 120, the cable is grey)."""
    r, b = rgb[..., 0].astype(int), rgb[..., 2].astype(int)
    return (r < 60) & (b > 60) & (b > r + 40)


def _first_water_row(frame: np.ndarray, col: int) -> int:
    """Topmost water row of a column, searched below the text overlay (rows >= 100)."""
    return 100 + int(np.argmax(_is_water(frame[100:, col])))


def _is_thrust(rgb: np.ndarray) -> np.ndarray:
    """Magenta thrust-arrow pixels (antialiased edges included)."""
    r, g, b = (rgb[..., i].astype(int) for i in range(3))
    return (r > 150) & (g < 80) & (b > 110)


def test_frame_shape_dtype_and_scale() -> None:
    frame = Renderer().render(_state())
    assert frame.shape == (400, 600, 3)
    assert frame.dtype == np.uint8
    small = Renderer(width=300, height=200, view_width=12.0, supersample=1)
    assert small.render(_state()).shape == (200, 300, 3)
    assert small.scale == pytest.approx(25.0)


def test_projection_pins_buoy_at_35_percent(renderer: Renderer) -> None:
    s = _state()
    # 600 px / 16 m = 37.5 px/m; bottom edge 2 m under H, so H is 8.667 m below the top
    assert renderer.to_pixel(s, X_B, H) == pytest.approx((210.0, (400 / 37.5 - 2.0) * 37.5))
    assert renderer.to_pixel(s, X_B + 1.0, H + 1.0) == pytest.approx((247.5, 287.5))
    # the camera follows the buoy: same pixel for another x_b
    s2 = dataclasses.replace(s, x_b=-3.0)
    assert renderer.to_pixel(s2, -3.0, H) == pytest.approx(renderer.to_pixel(s, X_B, H))


def test_buoy_pixels_and_clockwise_pitch(renderer: Renderer) -> None:
    s = _state(buoy_pitch=0.0)
    frame = renderer.render(s)
    c, r = renderer.to_pixel(s, X_B, H)
    assert _px(frame, c, r) == BUOY_COLOUR
    assert _px(frame, c + 0.3 * renderer.scale, r) == BUOY_COLOUR  # 0.3 m along the hull
    assert _px(frame, c, r - 1.0 * renderer.scale) != BUOY_COLOUR  # 1 m above: sky
    assert _px(frame, c + 0.6 * renderer.scale, r) != BUOY_COLOUR  # beyond the 0.4 m half length

    # pitched 0.3 rad clockwise: the +x end dips, e_x = (cos, -sin)
    th = 0.3
    sp = _state(buoy_pitch=th)
    fp = renderer.render(sp)
    d = 0.33
    down = renderer.to_pixel(sp, X_B + d * math.cos(th), H - d * math.sin(th))
    up = renderer.to_pixel(sp, X_B + d * math.cos(th), H + d * math.sin(th))
    assert _px(fp, *down) == BUOY_COLOUR
    assert _px(fp, *up) != BUOY_COLOUR


@pytest.mark.parametrize(
    ("tension", "colour"),
    [(-2.0, GAUGE_RED), (-0.01, GAUGE_RED), (0.0, GAUGE_ORANGE), (3.0, GAUGE_ORANGE),
     (5.0, GAUGE_ORANGE), (20.0, GAUGE_GREEN)],
)
def test_gauge_colour(renderer: Renderer, tension: float, colour: tuple[int, int, int]) -> None:
    assert gauge_colour(tension) == colour
    frame = renderer.render(_state(tension=tension))
    x0, y0, _, y1 = renderer.gauge_box
    assert renderer.gauge_box == (438, 12, 588, 26)  # 25 % of the width, top-right, 2 % margin
    assert _px(frame, x0 + 1, (y0 + y1) // 2) == colour


def test_gauge_fill_length(renderer: Renderer) -> None:
    frame = renderer.render(_state(tension=20.0, tension_limit=30.0))
    x0, y0, x1, y1 = renderer.gauge_box
    row = (y0 + y1) // 2
    full = x1 - x0  # 150 px for 30 N -> 20 N fills 100 px
    assert _px(frame, x0 + 0.6 * full, row) == GAUGE_GREEN
    assert _px(frame, x0 + 0.8 * full, row) == GAUGE_BACKGROUND
    over = renderer.render(_state(tension=-45.0))  # saturates at full scale, red
    assert _px(over, x1 - 2, row) == GAUGE_RED


def test_flat_sea_surface_at_mean_level(renderer: Renderer) -> None:
    s = _state(z_b=H + 4.0)  # buoy lifted out of the way
    frame = renderer.render(s)
    expected = renderer.to_pixel(s, X_B, H)[1]  # 325.0
    for col in (20, 150, 300, 500):
        first_water = _first_water_row(frame, col)
        assert abs(first_water - expected) <= 2.0, col


def test_surface_row_follows_wave_phase(renderer: Renderer) -> None:
    a, period = 0.5, 4.0
    k = (2 * math.pi / period) ** 2 / G
    crest = _waves(a, period, math.pi / 2 + k * X_B)  # sin(phase - k x_b) = +1 at t = 0
    trough = _waves(a, period, -math.pi / 2 + k * X_B)
    assert surface_elevation(crest, X_B, 0.0, H) == pytest.approx(H + a)
    assert surface_elevation(trough, X_B, 0.0, H) == pytest.approx(H - a)

    rows = {}
    for name, waves in (("crest", crest), ("trough", trough)):
        s = _state(z_b=H + 4.0, waves=waves)
        frame = renderer.render(s)
        col = int(renderer.to_pixel(s, X_B, H)[0])
        rows[name] = _first_water_row(frame, col)
        expected = renderer.to_pixel(s, X_B, surface_elevation(waves, X_B, 0.0, H))[1]
        assert abs(rows[name] - expected) <= 2.0, name
    # crest 306.25, trough 343.75: 1 m = 37.5 px apart
    assert rows["trough"] - rows["crest"] == pytest.approx(2 * a * renderer.scale, abs=2.0)

    # half a period later the crest at the buoy has become a trough
    s_half = _state(z_b=H + 4.0, waves=crest, t=period / 2)
    frame = renderer.render(s_half)
    col = int(renderer.to_pixel(s_half, X_B, H)[0])
    assert abs(_first_water_row(frame, col) - rows["trough"]) <= 1


def test_deterministic(renderer: Renderer) -> None:
    s = _state(t=3.21, waves=_waves(0.3, 5.0, 0.7), theta_u=0.2, buoy_pitch=-0.1, tension=-1.0,
               cable_slack=True)
    f1 = renderer.render(s)
    f2 = renderer.render(dataclasses.replace(s))
    f3 = Renderer().render(s)
    assert np.array_equal(f1, f2)
    assert np.array_equal(f1, f3)
    assert not np.array_equal(f1, renderer.render(dataclasses.replace(s, t=3.3)))


@pytest.mark.parametrize("theta_u", [0.5, -0.5])
def test_thrust_arrow_follows_pitch(renderer: Renderer, theta_u: float) -> None:
    thrust = 60.0  # 0.04 m/N -> 2.4 m arrow
    s = _state(theta_u=theta_u, thrust=thrust)
    frame = renderer.render(s)
    x_u, z_u = s.uav_position
    cu, ru = renderer.to_pixel(s, x_u, z_u)
    mask = _is_thrust(frame)
    rows, cols = np.nonzero(mask)
    right = int(np.sum(cols > cu + 3))
    left = int(np.sum(cols < cu - 3))
    assert right + left > 100
    if theta_u > 0:
        assert right > 10 * max(left, 1)
    else:
        assert left > 10 * max(right, 1)
    assert np.all(rows < ru + 3)  # the arrow points up
    # the tip lies at 2.4 m along (sin theta_u, cos theta_u)
    tip = renderer.to_pixel(s, x_u + 2.4 * math.sin(theta_u), z_u + 2.4 * math.cos(theta_u))
    dist = np.hypot(cols + 0.5 - tip[0], rows + 0.5 - tip[1])
    far = np.hypot(cols + 0.5 - cu, rows + 0.5 - ru).max()
    assert dist.min() < 2.0
    assert far == pytest.approx(2.4 * renderer.scale, abs=2.5)
    # no thrust, no arrow
    assert not _is_thrust(renderer.render(dataclasses.replace(s, thrust=0.0))).any()


def test_slack_cable_sags(renderer: Renderer) -> None:
    taut = _state()
    x_u, z_u = taut.uav_position
    mid = renderer.to_pixel(taut, 0.5 * (X_B + x_u), 0.5 * (H + z_u))

    def window(frame: np.ndarray, c: float, r: float, h: int = 3) -> np.ndarray:
        return frame[int(r) - h:int(r) + h + 1, int(c) - h:int(c) + h + 1].astype(int)

    ft = renderer.render(taut)
    assert (window(ft, *mid).max(axis=2) < 110).any()  # grey cable through the chord midpoint

    fs = renderer.render(dataclasses.replace(taut, cable_slack=True))
    w = window(fs, *mid)
    assert not (w.max(axis=2) < 110).any()
    assert not ((w[..., 0] > w[..., 1] + 40) & (w[..., 0] > 100)).any()
    sag_px = 0.08 * 7.0 * renderer.scale  # minimum sag 8 % of l = 21 px below the midpoint
    w = window(fs, mid[0], mid[1] + sag_px)
    assert ((w[..., 0] > w[..., 1] + 40) & (w[..., 0] > 100)).any()  # reddish slack cable


def _distinct_frames(renderer: Renderer, n: int) -> list[np.ndarray]:
    waves = _waves(0.3, 4.0, 0.0)
    return [renderer.render(_state(t=0.25 * i, waves=waves)) for i in range(n)]


def test_gif_five_frames(renderer: Renderer, tmp_path: Path) -> None:
    frames = _distinct_frames(renderer, 5)
    out = frames_to_file(frames, tmp_path / "sub" / "five.gif", fps=10)
    assert out == tmp_path / "sub" / "five.gif"
    assert sorted(p.name for p in out.parent.iterdir()) == ["five.gif"]  # no temp file left
    with Image.open(out) as im:
        assert im.format == "GIF"
        assert im.n_frames == 5
        assert im.size == (600, 400)
        durations = []
        for i in range(im.n_frames):
            im.seek(i)
            durations.append(im.info["duration"])
        assert durations == [100] * 5
        im.seek(0)
        first = np.asarray(im.convert("RGB")).astype(int)
    # palette quantisation keeps the picture close to the frame
    assert np.abs(first - frames[0]).mean() < 4.0


def test_gif_durations_keep_total() -> None:
    assert _gif_durations(3, 30.0) == [30, 40, 30]
    assert sum(_gif_durations(30, 30.0)) == 1000
    assert _gif_durations(4, 50.0) == [20] * 4


def test_frames_to_file_errors(renderer: Renderer, tmp_path: Path) -> None:
    frames = _distinct_frames(renderer, 2)
    with pytest.raises(ValueError, match="suffix"):
        frames_to_file(frames, tmp_path / "x.avi", fps=10)
    with pytest.raises(ValueError, match="no frames"):
        frames_to_file([], tmp_path / "x.gif", fps=10)
    with pytest.raises(ValueError, match="50"):
        frames_to_file(frames, tmp_path / "x.gif", fps=60)
    with pytest.raises(ValueError, match="shape"):
        frames_to_file([np.zeros((4, 4), np.uint8)], tmp_path / "x.gif", fps=10)
    assert list(tmp_path.iterdir()) == []


def test_mp4_without_imageio_ffmpeg(
    renderer: Renderer, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)
    with pytest.raises(RuntimeError, match="imageio-ffmpeg"):
        frames_to_file(_distinct_frames(renderer, 2), tmp_path / "x.mp4", fps=10)
    assert list(tmp_path.iterdir()) == []


def test_mp4_roundtrip(renderer: Renderer, tmp_path: Path) -> None:
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    out = frames_to_file(_distinct_frames(renderer, 5), tmp_path / "five.mp4", fps=10)
    n, secs = imageio_ffmpeg.count_frames_and_secs(str(out))
    assert n == 5
    assert secs == pytest.approx(0.5, abs=0.05)
    reader = imageio_ffmpeg.read_frames(str(out))
    meta = next(reader)
    reader.close()
    assert tuple(meta["size"]) == (600, 400)


class _FakeEnv(gym.Env):
    """A towed buoy moving at constant speed; ``render`` draws it with :class:`Renderer`."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(self, n_steps: int = 12) -> None:
        self.render_mode = "rgb_array"
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float64)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (2,), np.float64)
        self.n_steps = n_steps
        self.renderer = Renderer(width=160, height=120, supersample=1)
        self.waves = _waves(0.3, 4.0, 0.0)
        self.actions: list[np.ndarray] = []
        self.renders = 0

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self.k, self.x, self.theta = 0, 0.0, 0.0
        self.actions = []
        return np.array([self.x, self.theta]), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        self.actions.append(np.array(action))
        self.k += 1
        self.x += 0.05
        self.theta = 0.3 * float(np.asarray(action).ravel()[0])
        return np.array([self.x, self.theta]), 0.0, False, self.k >= self.n_steps, {}

    def render(self) -> np.ndarray:
        self.renders += 1
        return self.renderer.render(
            _state(t=0.05 * self.k, x_b=self.x, theta_u=self.theta, waves=self.waves)
        )


class _ConstPolicy:
    def __init__(self) -> None:
        self.starts: list[bool] = []

    def predict(
        self, obs: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True
    ) -> tuple[np.ndarray, Any]:
        assert deterministic
        self.starts.append(bool(np.asarray(episode_start).ravel()[0]))
        return np.array([0.5]), state


def _n_frames(path: Path) -> int:
    with Image.open(path) as im:
        return im.n_frames


def test_record_episode_random_actions(tmp_path: Path) -> None:
    env = _FakeEnv(n_steps=12)
    out = record_episode(env, path=tmp_path / "ep.gif", seed=3)
    assert out == tmp_path / "ep.gif"
    assert env.renders == 13  # reset frame + one per step
    assert _n_frames(out) == 13
    with Image.open(out) as im:
        assert im.size == (160, 120)
        assert im.info["duration"] == 50  # 20 fps
    first = [a.copy() for a in env.actions]
    record_episode(env, path=tmp_path / "ep2.gif", seed=3)
    assert all(np.array_equal(a, b) for a, b in zip(first, env.actions, strict=True))
    assert all(env.action_space.contains(a) for a in first)


def test_record_episode_policy_fps_and_max_steps(tmp_path: Path) -> None:
    env = _FakeEnv(n_steps=12)
    policy = _ConstPolicy()
    out = record_episode(env, policy, path=tmp_path / "ep.gif", fps=10)  # every 2nd step
    assert _n_frames(out) == 1 + 6
    assert policy.starts == [True] + [False] * 11
    assert all(np.array_equal(a, [0.5]) for a in env.actions)
    with Image.open(out) as im:
        assert im.info["duration"] == 100  # 10 fps: real time at 2 steps per frame

    out = record_episode(env, policy, path=tmp_path / "short.gif", max_steps=5)
    assert _n_frames(out) == 1 + 5
    assert len(env.actions) == 5


def test_record_episode_needs_rgb_array(tmp_path: Path) -> None:
    env = _FakeEnv()
    env.render = lambda: None  # type: ignore[method-assign]
    with pytest.raises(TypeError, match="rgb_array"):
        record_episode(env, path=tmp_path / "ep.gif")


def test_human_window_without_pygame(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "pygame", None)
    with pytest.raises(RuntimeError, match="pip install pygame"):
        HumanWindow()


def test_human_window_no_display(monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("pygame")
    monkeypatch.setenv("SDL_VIDEODRIVER", "no_such_driver")
    with pytest.raises(RuntimeError, match="display"):
        HumanWindow()


def test_human_window_dummy_driver(renderer: Renderer, monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("pygame")
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    win = HumanWindow(300, 200)
    try:
        assert win.show(renderer.render(_state()), fps=1000)
    finally:
        win.close()
    assert not win.show(renderer.render(_state()))
    win.close()  # idempotent
