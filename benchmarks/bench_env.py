"""Environment steps per second under a uniformly random policy on 40×40 (target: ≥ 50,000/s).

Run: python benchmarks/bench_env.py [--steps N]
Prints the fast path used by training (``step_fast``) and the Gymnasium ``step`` that builds the
observation, both on one core, resets included (a random policy ends an episode every few steps),
and the time of one ``rgb_array`` frame (what ``gymnasium.wrappers.RecordVideo`` records per step).
Numerics: pinned (``import qspirl``, docs/reproducibility.md); the environment's arithmetic is
Python's ``math``, which the pins leave alone.
"""

import argparse
import time

import numpy as np

from qspirl.env.grid import EnvConfig, GridNavEnv


def steps_per_second(env: GridNavEnv, actions: list[int], gym_api: bool) -> float:
    """Steps per second of a random-action loop that resets on every episode end."""
    episode = 0
    env.reset(seed=episode)
    start = time.perf_counter()
    for action in actions:
        if gym_api:
            _, _, terminated, truncated, _ = env.step(action)
        else:
            _, terminated, truncated = env.step_fast(action)
        if terminated or truncated:
            episode += 1
            env.reset(seed=episode)
    return len(actions) / (time.perf_counter() - start)


def frame_milliseconds(size: int, frames: int = 50) -> float:
    """Milliseconds per ``render()`` of a test layout's first frame."""
    env = GridNavEnv(EnvConfig.for_size(size), render_mode="rgb_array")
    env.reset(seed=2000)
    start = time.perf_counter()
    for _ in range(frames):
        env.render()
    return (time.perf_counter() - start) / frames * 1000


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=200_000)
    parser.add_argument("--size", type=int, default=40)
    args = parser.parse_args()
    actions = np.random.default_rng(0).integers(0, 5, size=args.steps).tolist()
    env = GridNavEnv(EnvConfig.for_size(args.size), training=True)
    fast = max(steps_per_second(env, actions, gym_api=False) for _ in range(3))
    gym = max(steps_per_second(env, actions, gym_api=True) for _ in range(3))
    print(f"{args.size}x{args.size} random policy, {args.steps} steps, best of 3")
    print(f"  step_fast (training path): {fast:10,.0f} steps/s  (target 50,000; ratio {fast / 50_000:.2f})")
    print(f"  gymnasium step():          {gym:10,.0f} steps/s")
    print(f"  render() rgb_array frame:  {frame_milliseconds(args.size):10.1f} ms")


if __name__ == "__main__":
    main()
