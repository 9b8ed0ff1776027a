"""Frames of the single and vector env: shape, change, frame skipping, bounded trail, real-time video."""

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import wmr_gym  # noqa: F401
from wmr_gym.env import WMRSlipEnv
from wmr_gym.rendering import FRAME_SHAPE, TRAIL_POINTS, default_render_every
from wmr_gym.vector_env import WMRSlipVectorEnv


def test_frames_have_the_documented_shape_and_change_between_steps():
    env = WMRSlipEnv(render_mode="rgb_array", render_every=1)
    env.reset(seed=0)
    first = env.render()
    assert first.shape == FRAME_SHAPE and first.dtype == np.uint8 and first.std() > 0
    env.step(np.array([1.0, 0.5]))
    second = env.render()
    assert second.shape == FRAME_SHAPE and not np.array_equal(first, second)
    env.close()
    with pytest.raises(ValueError, match="render_mode"):
        WMRSlipEnv(render_mode="ascii")


def test_a_new_picture_every_render_every_periods_held_in_between():
    env = WMRSlipEnv(render_mode="rgb_array", render_every=3)
    env.reset(seed=0)
    frames = [env.render()]
    for _ in range(7):
        env.step(np.array([1.0, 0.5]))
        frames.append(env.render())
    new = [k for k in range(1, 8) if frames[k] is not frames[k - 1]]
    assert new == [3, 6]
    assert not np.array_equal(frames[3], frames[0])
    env.reset(seed=1)  # a new episode draws at once
    assert env.render() is not frames[-1]


def test_render_every_default_and_checks():
    assert default_render_every(0.01) == 4 and default_render_every(0.04) == 1 and default_render_every(0.5) == 1
    assert gym.make("WMRSlip-v0", dt=0.02).metadata["render_fps"] == pytest.approx(50.0)
    with pytest.raises(ValueError, match="render_every"):
        WMRSlipEnv(render_mode="rgb_array", render_every=0)
    with pytest.raises(TypeError, match="render_every"):
        WMRSlipVectorEnv(render_mode="rgb_array", render_every=2.0)


def test_trail_is_bounded_and_ends_at_the_robot():
    env = WMRSlipEnv(render_mode="rgb_array", scenario="nominal", max_episode_steps=None)
    env.reset(seed=0)
    for _ in range(TRAIL_POINTS + 500):
        _, _, _, _, info = env.step(np.array([1.0, 1.0]))
    trail = env._scene.trail
    assert len(trail) == TRAIL_POINTS
    assert trail[-1] == pytest.approx(tuple(info["pose"][:2]))
    assert env.render().shape == FRAME_SHAPE


def test_recorded_video_plays_in_real_time(tmp_path: Path):
    import moviepy  # the dev extra's (and the video extra's)

    steps = 120  # 1.2 s at dt = 0.01 s
    env = gym.make("WMRSlip-v0", render_mode="rgb_array", scenario="paper", max_episode_steps=steps)
    env = gym.wrappers.RecordVideo(env, str(tmp_path / "videos"), episode_trigger=lambda episode: episode == 0, disable_logger=True)
    env.reset(seed=0)
    simulated = 0.0
    while True:
        _, _, terminated, truncated, info = env.step(np.array([1.0, 1.0]))
        simulated = info["t"]
        if terminated or truncated:
            break
    env.close()
    (video,) = (tmp_path / "videos").glob("*.mp4")
    clip = moviepy.VideoFileClip(str(video))
    frames, fps = clip.reader.n_frames, clip.fps
    clip.close()
    assert simulated == pytest.approx(steps * 0.01)
    assert frames == steps + 1  # the reset's frame, then one per control period
    assert abs(frames / fps - simulated) <= 1.0 / fps + 1e-9


def test_vector_env_renders_its_first_robot():
    env = gym.make_vec("WMRSlip-v0", num_envs=3, vectorization_mode="vector_entry_point", render_mode="rgb_array", render_every=1,
                       max_episode_steps=20)  # fmt: skip
    assert env.metadata["render_fps"] == pytest.approx(100.0)
    env.reset(seed=0)
    first = env.render()
    assert first.shape == FRAME_SHAPE
    scene = env.unwrapped._scene
    for _ in range(10):
        _, _, _, _, info = env.step(np.tile([1.0, 0.5], (3, 1)))
    assert scene.trail[-1] == pytest.approx(tuple(info["pose"][0, :2]))
    assert len(scene.trail) == 11
    assert not np.array_equal(env.render(), first)
    for _ in range(11):  # robot 0's episode ends at step 20; NextStep autoreset restarts it at step 21
        env.step(np.tile([1.0, 0.5], (3, 1)))
    assert len(scene.trail) == 1
    env.close()


def test_the_caption_shows_and_the_reference_point_is_drawn_over_the_robot():
    env = WMRSlipEnv(render_mode="rgb_array", render_every=1, scenario="paper")  # starts on the reference
    env.reset(seed=0)
    plain = env.render()
    env.set_render_caption("agent: fsmc")
    captioned = env.render()
    renderer = env._scene._renderer
    assert renderer._caption.get_text() == "agent: fsmc" and not np.array_equal(plain, captioned)
    x, y = renderer._target.get_data()  # the reference point, where the robot stands at t = 0
    column, row = renderer._axes.transData.transform((x[0], y[0]))
    pixel = captioned[FRAME_SHAPE[0] - int(round(row)), int(round(column))]
    assert pixel.min() > 230, f"the reference point's white face must be on top of the robot, got {pixel}"
    env.close()
    vector = WMRSlipVectorEnv(num_envs=2, render_mode="rgb_array", render_every=1, scenario="paper")
    vector.reset(seed=0)
    vector.set_render_caption("robot 0")
    vector.render()
    assert vector._scene._renderer._caption.get_text() == "robot 0"
    vector.close()
