"""Side-view rendering of the towed UAV-buoy system (x-z plane, z up).

:class:`Renderer` turns a :class:`RenderState` into an RGB frame, drawn with Pillow's
``ImageDraw`` (no matplotlib), supersampled and box-filtered down for smooth edges. A frame
shows the sky, the sea surface ``zeta(x, t)`` from the packed waves with the water filled in
below, the buoy (a rectangle pitched by ``theta_b``), the cable (a straight line, or a sagging
parabola when slack), the UAV (a body with two rotor arms, pitched by ``theta_u``), its thrust
vector, a tension gauge in the top-right corner and a text overlay (t, V, V_ref, T).

Conventions: pitch angles are measured clockwise in the x-z view, so a body axis ``e_x``
rotates to ``(cos theta, -sin theta)`` and the thrust axis ``e_z`` to ``(sin theta, cos theta)``.
The camera follows the buoy horizontally (the buoy sits at ``buoy_fraction`` of the width) and
keeps a fixed vertical range starting ``depth_below`` metres under the mean water level, with
square pixels (``width / view_width`` pixels per metre).

Frames are deterministic: the same state and renderer settings give identical pixels.

:class:`HumanWindow` shows frames in a pygame window (``human`` render mode); pygame is imported
only there and is optional.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from uavbuoy_gym.sea import surface_elevation

__all__ = [
    "BUOY_COLOUR",
    "CABLE_COLOUR",
    "GAUGE_GREEN",
    "GAUGE_ORANGE",
    "GAUGE_RED",
    "THRUST_COLOUR",
    "UAV_COLOUR",
    "HumanWindow",
    "RenderState",
    "Renderer",
    "gauge_colour",
]

RGB = tuple[int, int, int]

# palette (RGB)
SKY_TOP: RGB = (120, 170, 225)
SKY_HORIZON: RGB = (205, 225, 242)
WATER_SURFACE: RGB = (35, 110, 165)
WATER_DEEP: RGB = (10, 40, 85)
SURFACE_LINE: RGB = (190, 225, 245)
BUOY_COLOUR: RGB = (245, 125, 20)
BUOY_OUTLINE: RGB = (120, 50, 0)
CABLE_COLOUR: RGB = (45, 45, 45)
CABLE_SLACK_COLOUR: RGB = (150, 60, 60)
UAV_COLOUR: RGB = (40, 40, 55)
ROTOR_COLOUR: RGB = (95, 95, 110)
THRUST_COLOUR: RGB = (200, 20, 160)
TEXT_COLOUR: RGB = (15, 25, 45)
TICK_COLOUR: RGB = (150, 190, 215)
GAUGE_BACKGROUND: RGB = (55, 55, 60)
GAUGE_FRAME: RGB = (240, 240, 240)
GAUGE_GREEN: RGB = (40, 180, 60)
GAUGE_ORANGE: RGB = (245, 150, 20)
GAUGE_RED: RGB = (220, 35, 35)

# drawing sizes in metres (the UAV is drawn larger than life to stay readable)
UAV_BODY_HALF_LENGTH = 0.28  # half length of the fuselage (m)
UAV_BODY_HALF_HEIGHT = 0.09  # half height of the fuselage (m)
UAV_ARM = 0.62  # distance from the centre to a rotor hub along e_x (m)
UAV_MAST = 0.14  # rotor mast height along e_z (m)
UAV_ROTOR_HALF = 0.26  # half span of a rotor disc seen edge-on (m)
THRUST_ARROW_SCALE = 0.04  # thrust arrow length per newton of thrust (m/N): 80 N -> 3.2 m
THRUST_ARROW_HEAD = 0.3  # length of the arrow head (m)
GAUGE_WARN = 5.0  # tension below which the gauge turns orange (N); below 0 it is red


def gauge_colour(tension: float) -> RGB:
    """Gauge colour for a cable tension (N): green above 5 N, orange in [0, 5], red below 0."""
    if tension < 0.0:
        return GAUGE_RED
    if tension <= GAUGE_WARN:
        return GAUGE_ORANGE
    return GAUGE_GREEN


@dataclass(frozen=True)
class RenderState:
    """What one frame shows. Lengths in metres, angles in radians, forces in newtons.

    ``z`` is absolute (the mean water level is at ``mean_level``); pitch angles are clockwise.
    """

    t: float  # time (s)
    x_b: float  # buoy centre, horizontal (m)
    z_b: float  # buoy centre, absolute height (m)
    alpha: float  # cable elevation angle from +x (rad); UAV at x_b + l cos a, z_b + l sin a
    theta_u: float  # UAV pitch, clockwise (rad): thrust direction (sin theta_u, cos theta_u)
    thrust: float  # applied total thrust u1 (N), 0..80
    tension: float  # cable tension (N); negative draws the gauge red
    cable_length: float  # l (m)
    buoy_length: float  # l_b (m)
    buoy_height: float  # h_b (m)
    buoy_pitch: float  # theta_b, clockwise (rad)
    waves: np.ndarray  # packed sea (n, 6), see uavbuoy_gym.sea.pack_sea
    mean_level: float  # H, absolute height of the mean water level (m)
    v_buoy: float  # buoy speed (m/s), text overlay
    v_ref: float  # reference speed (m/s), text overlay
    cable_slack: bool = False  # draw the cable as a sagging curve
    # distance r between the attachment points (m): the elastic cable's UAV sits at r along
    # alpha; None: at the cable length (the rigid cable)
    distance: float | None = None
    tension_limit: float = 30.0  # full scale of the tension gauge (N)

    @property
    def uav_position(self) -> tuple[float, float]:
        """UAV centre ``(x_u, z_u)`` (m) from the buoy, the cable angle and the distance."""
        r = self.cable_length if self.distance is None else self.distance
        return self.x_b + r * math.cos(self.alpha), self.z_b + r * math.sin(self.alpha)


def _load_font(size: int) -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
    """Pillow's bundled font at ``size`` pixels (the bitmap default without FreeType)."""
    try:
        return ImageFont.load_default(size=size)
    except (TypeError, ImportError, OSError):  # Pillow < 10.1 or no FreeType
        return ImageFont.load_default()


def _vertical_gradient(
    width: int, height: int, top: RGB, bottom: RGB, start: float = 0.0
) -> Image.Image:
    """An RGB image ``width`` x ``height``: ``top`` down to row ``start``, then a linear fade
    to ``bottom`` at the last row."""
    rows = np.arange(height, dtype=float)
    f = np.clip((rows - start) / max(1.0, height - 1 - start), 0.0, 1.0)[:, None]
    rows = np.asarray(top, float)[None, :] * (1.0 - f) + np.asarray(bottom, float)[None, :] * f
    arr = np.repeat(np.round(rows).astype(np.uint8)[:, None, :], width, axis=1)
    return Image.fromarray(arr, "RGB")


class Renderer:
    """Draws :class:`RenderState` frames of ``height`` x ``width`` pixels.

    Args:
        width, height: frame size (pixels).
        view_width: horizontal extent of the view (m); the scale is ``width / view_width``
            pixels per metre in both directions.
        supersample: drawing resolution factor; the frame is drawn ``supersample`` times larger
            and box-filtered down (1 = no antialiasing, fastest).
        buoy_fraction: horizontal position of the buoy in the frame, fraction of the width.
        depth_below: depth below the mean water level shown at the bottom edge (m); the view
            spans ``height / scale`` metres upward from there (-2 m .. +8.7 m at 600 x 400).
    """

    def __init__(
        self,
        width: int = 600,
        height: int = 400,
        view_width: float = 16.0,
        *,
        supersample: int = 2,
        buoy_fraction: float = 0.35,
        depth_below: float = 2.0,
    ) -> None:
        if width < 16 or height < 16:
            raise ValueError(f"frame too small: {width} x {height} pixels")
        if not view_width > 0.0:
            raise ValueError(f"view_width must be positive, got {view_width}")
        if supersample < 1:
            raise ValueError(f"supersample must be >= 1, got {supersample}")
        self.width = int(width)
        self.height = int(height)
        self.view_width = float(view_width)
        self.supersample = int(supersample)
        self.buoy_fraction = float(buoy_fraction)
        self.depth_below = float(depth_below)
        #: pixels per metre in the output frame
        self.scale = self.width / self.view_width
        #: visible height of the view (m)
        self.view_height = self.height / self.scale

        ss = self.supersample
        self._w, self._h = self.width * ss, self.height * ss
        self._k = self.scale * ss  # drawing pixels per metre
        self._sky = _vertical_gradient(self._w, self._h, SKY_TOP, SKY_HORIZON)
        # water: surface colour down to 0.6 m below the mean level, darker towards the bottom
        fade_row = (self.view_height - self.depth_below + 0.6) * self._k
        self._water = _vertical_gradient(self._w, self._h, WATER_SURFACE, WATER_DEEP, fade_row)
        self._font = _load_font(max(8, round(0.034 * self.height * ss)))
        self._small_font = _load_font(max(7, round(0.026 * self.height * ss)))
        # sea surface sampled every output pixel column (at column centres), plus both edges
        n = self.width + 1
        self._surface_cols = np.concatenate(([0.0], (np.arange(n - 1) + 0.5) * ss, [self._w]))
        # tension gauge box in output pixels (x0, y0, x1, y1), inclusive-exclusive
        gw = max(40, round(0.25 * self.width))
        gh = max(6, round(0.035 * self.height))
        margin = max(4, round(0.02 * self.width))
        self.gauge_box = (self.width - margin - gw, margin, self.width - margin, margin + gh)

    # ---------------------------------------------------------------- geometry

    def view_origin(self, s: RenderState) -> tuple[float, float]:
        """World coordinates ``(x_left, z_top)`` (m) of the frame's top-left corner."""
        x_left = s.x_b - self.buoy_fraction * self.view_width
        z_top = s.mean_level - self.depth_below + self.view_height
        return x_left, z_top

    def to_pixel(self, s: RenderState, x: float, z: float) -> tuple[float, float]:
        """Output-frame pixel coordinates ``(column, row)`` of the world point ``(x, z)`` (m).

        Pixel ``(c, r)`` covers ``[c, c+1) x [r, r+1)``; index the frame as
        ``frame[int(r), int(c)]``.
        """
        x_left, z_top = self.view_origin(s)
        return (x - x_left) * self.scale, (z_top - z) * self.scale

    # ---------------------------------------------------------------- drawing

    def render(self, s: RenderState) -> np.ndarray:
        """Draw one frame: an ``(height, width, 3)`` uint8 RGB array."""
        x_left, z_top = self.view_origin(s)
        k = self._k
        ss = self.supersample

        def px(x: float, z: float) -> tuple[float, float]:
            return (x - x_left) * k, (z_top - z) * k

        img = self._sky.copy()
        draw = ImageDraw.Draw(img)
        self._draw_sea(img, draw, s, x_left, z_top)

        x_u, z_u = s.uav_position
        self._draw_cable(draw, s, px(s.x_b, s.z_b), px(x_u, z_u))
        self._draw_body(
            draw, px, s.x_b, s.z_b, s.buoy_pitch, 0.5 * s.buoy_length, 0.5 * s.buoy_height,
            BUOY_COLOUR, BUOY_OUTLINE,
        )
        self._draw_thrust(draw, px, x_u, z_u, s.theta_u, s.thrust)
        self._draw_uav(draw, px, x_u, z_u, s.theta_u)
        self._draw_overlay(draw, s)

        if ss > 1:
            img = img.reduce(ss)
        return np.asarray(img, dtype=np.uint8).copy()

    def _draw_sea(
        self, img: Image.Image, draw: ImageDraw.ImageDraw, s: RenderState, x_left: float,
        z_top: float,
    ) -> None:
        """Water below the surface profile zeta(x, t), the surface line, and x ticks."""
        k = self._k
        waves = np.ascontiguousarray(s.waves, dtype=np.float64).reshape(-1, 6)
        t, h = float(s.t), float(s.mean_level)
        pts = [
            (float(c), (z_top - surface_elevation(waves, x_left + c / k, t, h)) * k)
            for c in self._surface_cols
        ]
        mask = Image.new("L", img.size, 0)
        ImageDraw.Draw(mask).polygon([*pts, (self._w, self._h), (0, self._h)], fill=255)
        img.paste(self._water, (0, 0), mask)
        draw.line(pts, fill=SURFACE_LINE, width=max(1, round(1.5 * self.supersample)))

        # ground-fixed ticks every metre along the bottom (labels every 5 m) show the motion
        ss = self.supersample
        tick = 5 * ss
        for xm in range(math.ceil(x_left), math.floor(x_left + self.view_width) + 1):
            c = (xm - x_left) * k
            long = xm % 5 == 0
            draw.line([(c, self._h - 1), (c, self._h - 1 - (2 * tick if long else tick))],
                      fill=TICK_COLOUR, width=ss)
            if long and c + 40 * ss < self._w:
                draw.text((c + 2 * ss, self._h - 2 * tick), f"{xm} m", fill=TICK_COLOUR,
                          font=self._small_font, anchor="ls")

    def _draw_cable(
        self, draw: ImageDraw.ImageDraw, s: RenderState, a: tuple[float, float],
        b: tuple[float, float],
    ) -> None:
        """Cable from the buoy ``a`` to the UAV ``b`` (drawing pixels)."""
        width = max(1, round(1.5 * self.supersample))
        if not s.cable_slack:
            draw.line([a, b], fill=CABLE_COLOUR, width=width)
            return
        # parabola with the sag that makes its arc length the cable length (shallow-sag
        # approximation L = c + 8 d^2 / (3 c)); at least 8 % of the length so it reads as slack
        chord = math.hypot(b[0] - a[0], b[1] - a[1])
        length = s.cable_length * self._k
        sag = math.sqrt(max(0.0, 3.0 * chord * (length - chord) / 8.0)) if chord > 0 else 0.0
        sag = max(sag, 0.08 * length)
        n = 32
        pts = []
        for i in range(n + 1):
            u = i / n
            pts.append((a[0] + u * (b[0] - a[0]),
                        a[1] + u * (b[1] - a[1]) + 4.0 * sag * u * (1.0 - u)))
        draw.line(pts, fill=CABLE_SLACK_COLOUR, width=width, joint="curve")

    @staticmethod
    def _body_axes(theta: float) -> tuple[tuple[float, float], tuple[float, float]]:
        """Body axes ``e_x, e_z`` in world coordinates for a clockwise pitch theta (rad)."""
        c, sn = math.cos(theta), math.sin(theta)
        return (c, -sn), (sn, c)

    def _draw_body(
        self, draw: ImageDraw.ImageDraw, px: Any, x: float, z: float, theta: float,
        half_l: float, half_h: float, fill: RGB, outline: RGB,
    ) -> None:
        """A rectangle ``2 half_l x 2 half_h`` (m) centred at ``(x, z)``, pitched by theta."""
        ex, ez = self._body_axes(theta)
        corners = [
            px(x + i * half_l * ex[0] + j * half_h * ez[0],
               z + i * half_l * ex[1] + j * half_h * ez[1])
            for i, j in ((-1, -1), (1, -1), (1, 1), (-1, 1))
        ]
        draw.polygon(corners, fill=fill, outline=outline, width=max(1, self.supersample // 2))

    def _draw_uav(
        self, draw: ImageDraw.ImageDraw, px: Any, x: float, z: float, theta: float
    ) -> None:
        """Quadrotor seen from the side: arms, masts, edge-on rotor discs and the fuselage."""
        ss = self.supersample
        ex, ez = self._body_axes(theta)

        def at(a: float, b: float) -> tuple[float, float]:  # body coordinates (m) -> pixels
            return px(x + a * ex[0] + b * ez[0], z + a * ex[1] + b * ez[1])

        draw.line([at(-UAV_ARM, 0.0), at(UAV_ARM, 0.0)], fill=UAV_COLOUR, width=2 * ss)
        for side in (-1.0, 1.0):
            hub = side * UAV_ARM
            draw.line([at(hub, 0.0), at(hub, UAV_MAST)], fill=UAV_COLOUR, width=2 * ss)
            draw.line([at(hub - UAV_ROTOR_HALF, UAV_MAST), at(hub + UAV_ROTOR_HALF, UAV_MAST)],
                      fill=ROTOR_COLOUR, width=2 * ss)
        self._draw_body(draw, px, x, z, theta, UAV_BODY_HALF_LENGTH, UAV_BODY_HALF_HEIGHT,
                        UAV_COLOUR, UAV_COLOUR)

    def _draw_thrust(
        self, draw: ImageDraw.ImageDraw, px: Any, x: float, z: float, theta: float, thrust: float
    ) -> None:
        """Arrow from the UAV centre along the thrust axis, ``THRUST_ARROW_SCALE`` m per N."""
        length = THRUST_ARROW_SCALE * max(0.0, float(thrust))
        if length <= 0.0:
            return
        _, d = self._body_axes(theta)
        n = (d[1], -d[0])  # normal to the arrow
        head = min(THRUST_ARROW_HEAD, 0.6 * length)
        tip = (x + length * d[0], z + length * d[1])
        base = (tip[0] - head * d[0], tip[1] - head * d[1])
        half = 0.45 * head
        width = max(1, round(2.5 * self.supersample))
        draw.line([px(x, z), px(*base)], fill=THRUST_COLOUR, width=width)
        draw.polygon(
            [px(*tip), px(base[0] + half * n[0], base[1] + half * n[1]),
             px(base[0] - half * n[0], base[1] - half * n[1])],
            fill=THRUST_COLOUR,
        )

    def _draw_overlay(self, draw: ImageDraw.ImageDraw, s: RenderState) -> None:
        """Text (t, V, V_ref, T) in the top-left corner and the tension gauge top-right."""
        ss = self.supersample
        margin = self.gauge_box[1] * ss
        text = (
            f"t = {s.t:6.2f} s\n"
            f"V = {s.v_buoy:5.2f} m/s   V_ref = {s.v_ref:5.2f} m/s\n"
            f"T = {s.tension:6.2f} N" + ("   SLACK" if s.cable_slack else "")
        )
        spacing = round(0.2 * getattr(self._font, "size", 20))
        draw.multiline_text((margin, margin), text, fill=TEXT_COLOUR, font=self._font,
                            spacing=spacing)

        x0, y0, x1, y1 = (v * ss for v in self.gauge_box)
        colour = gauge_colour(s.tension)
        limit = s.tension_limit if s.tension_limit > 0.0 else 1.0
        frac = min(1.0, abs(s.tension) / limit)
        fill_w = max(3 * ss, round(frac * (x1 - x0)))
        draw.rectangle([x0, y0, x1 - 1, y1 - 1], fill=GAUGE_BACKGROUND)
        draw.rectangle([x0, y0, x0 + fill_w - 1, y1 - 1], fill=colour)
        warn = x0 + round(GAUGE_WARN / limit * (x1 - x0))
        if warn < x1:
            draw.line([(warn, y0), (warn, y1 - 1)], fill=GAUGE_FRAME, width=ss)
        draw.rectangle([x0 - ss, y0 - ss, x1 - 1 + ss, y1 - 1 + ss], outline=GAUGE_FRAME, width=ss)
        draw.text((x0 - 3 * ss, (y0 + y1) / 2), "T", fill=TEXT_COLOUR, font=self._font, anchor="rm")
        draw.text((x1, y1 + 3 * ss), f"{limit:g} N full scale", fill=TEXT_COLOUR,
                  font=self._small_font, anchor="ra")

    def close(self) -> None:
        """Release resources (nothing is held; kept for symmetry with :class:`HumanWindow`)."""


class HumanWindow:
    """A pygame window that shows RGB frames (the ``human`` render mode).

    Args:
        width, height: window size (pixels); frames of another size are scaled to it.
        caption: window title.

    Raises:
        RuntimeError: when pygame is not installed (``pip install pygame``) or no display can
            be opened (set ``DISPLAY``, or ``SDL_VIDEODRIVER=dummy`` to run headless).
    """

    def __init__(self, width: int = 600, height: int = 400, caption: str = "uavbuoy") -> None:
        os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
        try:
            import pygame
        except ImportError as exc:
            raise RuntimeError(
                "render_mode='human' needs pygame: install it with `pip install pygame`"
            ) from exc
        self._pg = pygame
        try:
            pygame.display.init()
            self._screen = pygame.display.set_mode((int(width), int(height)))
        except pygame.error as exc:
            pygame.display.quit()
            raise RuntimeError(
                f"render_mode='human' could not open a display ({exc}); run it on a desktop, "
                "set DISPLAY, or set SDL_VIDEODRIVER=dummy for a headless run"
            ) from exc
        pygame.display.set_caption(caption)
        self._clock = pygame.time.Clock()
        self.size = (int(width), int(height))
        #: False once the user has closed the window or :meth:`close` was called
        self.is_open = True

    def show(self, frame: np.ndarray, fps: float | None = None) -> bool:
        """Display an ``(h, w, 3)`` uint8 frame; wait to keep ``fps`` frames per second.

        Returns:
            False if the window has been closed (the frame is then not shown), else True.
        """
        if not self.is_open:
            return False
        pg = self._pg
        for event in pg.event.get():
            if event.type == pg.QUIT:
                self.close()
                return False
        arr = np.ascontiguousarray(frame[..., :3], dtype=np.uint8)
        surface = pg.surfarray.make_surface(arr.swapaxes(0, 1))
        if surface.get_size() != self.size:
            surface = pg.transform.smoothscale(surface, self.size)
        self._screen.blit(surface, (0, 0))
        pg.display.flip()
        if fps:
            self._clock.tick(fps)
        return True

    def close(self) -> None:
        """Close the window (safe to call more than once)."""
        if self.is_open:
            self.is_open = False
            self._pg.display.quit()
