"""The Gymnasium environments (orchestrator.studies.envs): the API checked by Gymnasium's own
checker, seeding, the reward's definition, rendering."""
from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import orchestrator.studies.envs  # noqa: F401


@pytest.mark.parametrize("env_id", ["RoboFish/Waypoint-v0", "RoboFish/Swim-v0"])
def test_the_environments_pass_gymnasiums_checker(fmu_dir, env_id):
    env = gym.make(env_id, fmu_dir=fmu_dir, render_mode="rgb_array")
    check_env(env.unwrapped, skip_render_check=False)
    env.close()


def test_a_seed_gives_the_same_target_and_episode_and_the_reward_is_the_distance_gained(fmu_dir):
    env = gym.make("RoboFish/Waypoint-v0", fmu_dir=fmu_dir)
    first, info = env.reset(seed=7)
    assert 3.0 <= info["distance_m"] <= 6.0 and abs(math.atan2(first[1], first[0])) <= math.pi / 2
    action = np.array([1.0, math.radians(42.0), 0.1], dtype=np.float32)
    runs = []
    for _ in range(2):
        obs, info = env.reset(seed=7)
        before, rewards = info["distance_m"], []
        for _ in range(30):
            obs, reward, terminated, truncated, info = env.step(action)
            rewards.append(reward)
        runs.append((obs, rewards))
        assert sum(rewards) == pytest.approx(before - info["distance_m"] - 0.01 * 30)
    assert np.array_equal(runs[0][0], runs[1][0]) and runs[0][1] == runs[1][1]
    other, _ = env.reset(seed=8)
    assert not np.array_equal(other, first)
    env.close()


def test_the_render_shows_the_fish_in_rgb(fmu_dir):
    env = gym.make("RoboFish/Swim-v0", fmu_dir=fmu_dir, render_mode="rgb_array")
    env.reset(seed=0)
    for action in (env.action_space.high, env.action_space.low, env.action_space.sample()):   # the bounds too
        env.step(action)
    image = env.render()
    assert image.dtype == np.uint8 and image.shape[2] == 3 and image.shape[0] >= 200
    assert (np.abs(image.astype(int) - [255, 127, 14]).sum(axis=2) < 60).any()     # the orange hull
    env.close()


def test_a_coarser_coupling_step_is_a_choice_that_must_divide_the_control_period(fmu_dir):
    with pytest.raises(ValueError, match="coupling_step must divide the control period 0.1 s"):
        gym.make("RoboFish/Swim-v0", fmu_dir=fmu_dir, coupling_step=0.03)
    fast = gym.make("RoboFish/Swim-v0", fmu_dir=fmu_dir, coupling_step=0.025)
    assert fast.unwrapped.sim.base_step == 0.025
    fast.reset(seed=0)
    assert np.isfinite(fast.step(np.array([1.0, 0.7, 0.0], dtype=np.float32))[0]).all()
    fast.close()
