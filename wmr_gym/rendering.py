"""Drawing of WMRSlip-v0 with matplotlib: reference, recent path, robot, wind and slip, on metre axes.

A frame is 512 x 384 RGB (:data:`FRAME_SHAPE`): square axes in metres on the left, the legend and
the episode's time and disturbance (wind p(t), slip ratios, angular slip) on the right, outside the
data, and above them the caption (:meth:`Scene.set_caption`: what drives the robot, an agent's name).
The reference point now is drawn last, over the robot, so it shows when the robot is on it.
Everything that does not move (axes, ticks, the reference path over the horizon, the legend) is drawn
once per episode into a background that each frame restores (matplotlib blitting); a frame then draws
only the moving artists, a few milliseconds instead of a full redraw. When the robot leaves the view,
the view grows to hold it and the background is drawn again.

:class:`Scene` is what an env keeps: the bounded trail of the robot's last :data:`TRAIL_POINTS`
positions, frame skipping (a new picture every ``render_every`` control periods, the last one held
in between, so a video at one frame per period plays in real time at ``1 / (render_every dt)``
pictures per second), and the matplotlib figure, created at the first frame (importing this module
does not import matplotlib).
"""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np

from wmr_gym.disturbances import Disturbance
from wmr_gym.scenarios import DEFAULT_MAX_EPISODE_STEPS, WMRConfig
from wmr_gym.trajectories import Reference

FRAME_SHAPE = (384, 512, 3)
"""(height, width, RGB) of an ``rgb_array`` frame."""
TRAIL_POINTS = 1000
"""Positions of the drawn trail: the robot's last 1000 control periods (10 s at dt = 0.01 s)."""
PICTURES_PER_SECOND = 25
"""Pictures per simulated second the default ``render_every`` aims at."""
ARROW_SECONDS = 0.2
"""The wind and slip arrows are the velocity times this [s]: the way each would carry the robot in 0.2 s."""
VIEW_MARGIN = 0.5
"""Margin [m] of the view around the reference path and the robot."""
REFERENCE_SAMPLES = 400
FONT = 10
"""Font size [pt] of the axis labels (ticks, legend and slip one smaller, the time and the caption two larger)."""


def default_render_every(dt: float) -> int:
    """Control periods per picture: the nearest to 1 / (PICTURES_PER_SECOND dt), at least 1 (4 at dt = 0.01 s)."""
    return max(1, round(1.0 / (PICTURES_PER_SECOND * dt)))


class Scene:
    """One robot's trail, frame skipping and figure, for an env in ``mode`` ("rgb_array" or "human")."""

    def __init__(self, mode: str, config: WMRConfig, render_every: int) -> None:
        self.mode = mode
        self.config = config
        self.render_every = render_every
        self.trail: deque[tuple[float, float]] = deque(maxlen=TRAIL_POINTS)
        self._renderer: Renderer | None = None
        self._reference: Reference | None = None
        self._disturbance: Disturbance | None = None
        self._frame: np.ndarray | None = None
        self._frame_step = 0
        self.caption = ""

    def set_caption(self, caption: str) -> None:
        """The text above the frame's legend (an agent's name); a new picture is drawn at the next frame."""
        self.caption = str(caption)
        self._frame = None
        if self._renderer is not None:
            self._renderer.set_caption(self.caption)

    def start(self, reference: Reference, disturbance: Disturbance, x: float, y: float) -> None:
        """A new episode of the robot, starting at (x, y) with ``reference`` and ``disturbance`` (one
        robot's, Python numbers)."""
        self._reference, self._disturbance = reference, disturbance
        self.trail.clear()
        self.trail.append((x, y))
        self._frame = None
        if self._renderer is not None:
            self._renderer.reset(reference, disturbance, self.config, (x, y))

    def moved(self, x: float, y: float) -> None:
        """The robot's position after a step."""
        self.trail.append((x, y))

    def due(self, steps: int) -> bool:
        """Whether the picture at step ``steps`` of the episode is a new one (else the last is held)."""
        return self._frame is None or steps - self._frame_step >= self.render_every

    def frame(self, state: Any) -> np.ndarray | None:
        """The frame at ``state`` (one robot's): a new picture if one is due, else the last one (the same
        array); human mode draws on the window and returns None."""
        if not self.due(int(state.steps)):
            return self._frame if self.mode == "rgb_array" else None
        if self._renderer is None:
            self._renderer = Renderer(self.mode)
            self._renderer.set_caption(self.caption)
            self._renderer.reset(self._reference, self._disturbance, self.config, self.trail[0])
        self._frame = self._renderer.draw(state, self._disturbance, self.trail)
        self._frame_step = int(state.steps)
        if self.mode == "human":
            self._frame = np.empty(0)  # a picture was shown: held until the next is due
            return None
        return self._frame

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def rendered(scene: Scene | None, state: Any) -> np.ndarray | None:
    """An env's ``render()``: the frame of its ``scene`` at ``state`` (one robot's); a warning and None
    without a render_mode, RuntimeError before the first reset."""
    if scene is None:
        from gymnasium import logger

        logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
        return None
    if state is None:
        raise RuntimeError("call reset() before render()")
    return scene.frame(state)


class Renderer:
    """Keeps one figure; ``draw`` returns an RGB array (rgb_array) or shows the window (human)."""

    def __init__(self, mode: str) -> None:
        import matplotlib
        from matplotlib.patches import Polygon

        height, width, _ = FRAME_SHAPE
        dpi = 80
        if mode == "rgb_array":
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure

            self._figure = Figure(figsize=(width / dpi, height / dpi), dpi=dpi)
            FigureCanvasAgg(self._figure)
            self._pyplot = None
        else:
            import matplotlib.pyplot as plt

            matplotlib.interactive(True)
            self._figure = plt.figure(figsize=(width / dpi, height / dpi), dpi=dpi)
            self._pyplot = plt
        self._mode = mode
        animated = mode == "rgb_array"  # drawn by hand over the restored background
        ax = self._axes = self._figure.add_axes((0.11, 0.11, 0.56, 0.84))
        ax.set_xlabel("x [m]", fontsize=FONT)
        ax.set_ylabel("y [m]", fontsize=FONT)
        ax.tick_params(labelsize=FONT - 1)
        ax.grid(True, lw=0.3, alpha=0.5)
        ax.set_aspect("equal", adjustable="box")
        (self._reference_line,) = ax.plot([], [], "k--", lw=1, label="reference")
        (self._trail_line,) = ax.plot([], [], "C0", lw=1.5, label=f"robot, last {TRAIL_POINTS} steps", animated=animated)
        self._body = ax.add_patch(Polygon(np.zeros((3, 2)), closed=True, color="C1", label="robot", animated=animated))
        (self._target,) = ax.plot([], [], "o", color="k", markerfacecolor="white", markeredgewidth=1.8, ms=7, label="reference now",
                                  zorder=6, animated=animated)  # fmt: skip
        self._arrows = {}
        for name, colour, label in (("wind", "C2", "wind"), ("slip", "C4", "slip velocity")):
            (shaft,) = ax.plot([], [], color=colour, lw=1.5, label=f"{label} x {ARROW_SECONDS:g} s", animated=animated)
            head = ax.add_patch(Polygon(np.zeros((3, 2)), closed=True, color=colour, animated=animated))
            self._arrows[name] = (shaft, head)
        handles = [self._reference_line, self._trail_line, self._target, self._body, *(shaft for shaft, _ in self._arrows.values())]
        self._caption = self._figure.text(0.69, 0.955, "", fontsize=FONT + 2, fontweight="bold", va="top")
        self._figure.legend(handles=handles, loc="upper left", bbox_to_anchor=(0.68, 0.88), fontsize=FONT - 1, frameon=False,
                            handlelength=1.5)  # fmt: skip
        self._episode_text = self._figure.text(0.69, 0.11, "", fontsize=FONT - 1, va="bottom")
        self._time = self._figure.text(0.69, 0.36, "", fontsize=FONT + 2, va="bottom", animated=animated)
        # the reference point last: drawn over the robot
        self._moving = (self._trail_line, self._body, *(a for pair in self._arrows.values() for a in pair), self._target, self._time)
        self._background = None

    def set_caption(self, caption: str) -> None:
        self._caption.set_text(caption)
        self._background = None  # the caption is part of the background

    def reset(self, reference: Reference, disturbance: Disturbance, config: WMRConfig, start: tuple[float, float]) -> None:
        """A new episode: the reference path over the horizon, the episode's slip, and a view around
        the path and the start."""
        self._episode_text.set_text(f"slip ratios (eq. 24)\n  k_t = {disturbance.k_t:+.2f}, k_s = {disturbance.k_s:+.2f}\n"
                                    f"angular slip\n  omega_s = {disturbance.omega_s:+.2f} rad/s")
        horizon = (config.max_episode_steps or DEFAULT_MAX_EPISODE_STEPS) * config.dt
        path = np.array([reference.evaluate(float(t))[:2] for t in np.linspace(0.0, horizon, REFERENCE_SAMPLES)])
        self._reference = reference
        self._reference_line.set_data(*path.T)
        self._span = np.vstack((path, start))
        self._set_view(self._span)

    def _set_view(self, points: np.ndarray) -> None:
        """Square limits holding ``points`` with a margin; the background is drawn again at the next frame."""
        low, high = points.min(axis=0) - VIEW_MARGIN, points.max(axis=0) + VIEW_MARGIN
        centre, half = (low + high) / 2, (high - low).max() / 2
        self._view = (centre - half, centre + half)
        self._axes.set_xlim(centre[0] - half, centre[0] + half)
        self._axes.set_ylim(centre[1] - half, centre[1] + half)
        self._background = None

    def draw(self, state: Any, disturbance: Disturbance, trail: deque[tuple[float, float]]) -> np.ndarray | None:
        """The scene at ``state``, with the ``trail`` of recent (x, y)."""
        position = np.array([state.x, state.y])
        low, high = self._view
        if (position < low + 0.5 * VIEW_MARGIN).any() or (position > high - 0.5 * VIEW_MARGIN).any():
            self._span = np.vstack((self._span, position, 2.0 * position - self._span.mean(axis=0)))  # grow past the robot
            self._set_view(self._span)
        self._trail_line.set_data(*np.array(trail).T)
        ref_x, ref_y = self._reference.evaluate(state.t)[:2]
        self._target.set_data([ref_x], [ref_y])
        heading = np.array([np.cos(state.theta), np.sin(state.theta)])
        normal = np.array([-heading[1], heading[0]])
        tip = position + 0.15 * heading
        self._body.set_xy(np.array([tip, tip - 0.25 * heading + 0.08 * normal, tip - 0.25 * heading - 0.08 * normal]))
        v_t, v_s = disturbance.slip_velocities(state.v)
        velocities = {"wind": np.array(disturbance.wind(state.t)), "slip": v_t * heading - v_s * normal}  # eq. 23
        head = 0.03 * (high - low)[0]  # arrow head size [m], 3 % of the view
        for name, velocity in velocities.items():
            shaft, tip_patch = self._arrows[name]
            end = position + ARROW_SECONDS * velocity
            along = velocity / max(float(np.hypot(*velocity)), 1e-12)
            across = np.array([-along[1], along[0]])
            shaft.set_data(*np.array((position, end)).T)
            tip_patch.set_xy(np.array((end + head * along, end - head * along + 0.5 * head * across,
                                       end - head * along - 0.5 * head * across)))  # fmt: skip
        self._time.set_text(f"t = {state.t:.2f} s")
        canvas = self._figure.canvas
        if self._mode == "human":
            canvas.draw_idle()
            self._pyplot.pause(1e-3)
            return None
        if self._background is None:
            canvas.draw()  # everything but the animated artists
            self._background = canvas.copy_from_bbox(self._figure.bbox)
        canvas.restore_region(self._background)
        for artist in self._moving:
            self._figure.draw_artist(artist)
        return np.asarray(canvas.buffer_rgba())[..., :3].copy()

    def close(self) -> None:
        if self._pyplot is not None:
            self._pyplot.close(self._figure)
