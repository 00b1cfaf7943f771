"""Environment throughput: emulated Atari frames per second, one process, one table.

Rows (same game, random actions, one core unless stated):
  (a) raw ale-py: ALEInterface.act k times (k ~ U{2,3,4}) + getScreenRGB, the emulator's limit
  (b) saac: gymnasium.make("saac/<Game>-v0"), the paper's pipeline in one native call per step
  (c) the same pipeline in Python: AtariEnv(frameskip=(2, 5)) + crop + cv2.resize(INTER_AREA)
      + float / 255 + numpy running normaliser + CHW
  (d) ale-py's C++ AtariVectorEnv, one env, frameskip 3 (fixed skip, no crop, 84x84 gray)
Then the preprocessing kernel alone against cv2 + numpy per frame, and SB3's SubprocVecEnv with
1 and 2 workers. Rows are measured in interleaved rounds and each keeps its best round, so a
noisy machine hurts all rows alike. Goals: (b)/(a) >= 0.95, (b)/(c) >= 1.3, kernel >= 3x
cv2+numpy, 2 workers >= 1.8x one.

    python benchmarks/env_throughput.py --steps 3000 --rounds 3
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import cv2
import gymnasium as gym
import numpy as np
from ale_py import ALEInterface, LoggerMode, roms
from ale_py.env import AtariEnv
from ale_py.registration import rom_id_to_name

import saac
from saac import _core
from saac.cli import parse_dataclass_args
from saac.envs import facts


@dataclass
class Args:
    game: str = "seaquest"
    """ALE ROM id of the game to step."""
    steps: int = 3000
    """agent steps per round and row."""
    rounds: int = 3
    """interleaved rounds; each row keeps its best."""
    kernel_frames: int = 3000
    """frames for the kernel-alone comparison."""
    vec_steps: int = 1500
    """steps per worker for the SubprocVecEnv rows."""
    seed: int = 0
    """seed of the envs and the action draws."""


def parse_args() -> Args:
    return parse_dataclass_args(Args, __doc__.splitlines()[0])


def raw_ale(args: Args) -> Callable[[], float]:
    ale = ALEInterface()
    ale.setLoggerMode(LoggerMode.Error)
    ale.setInt("random_seed", args.seed)
    ale.setFloat("repeat_action_probability", 0.0)
    ale.loadROM(roms.get_rom_path(args.game))
    actions = ale.getMinimalActionSet()
    screen = np.zeros((210, 160, 3), np.uint8)

    def run() -> float:
        ale.reset_game()
        rng = np.random.default_rng(args.seed)
        frames = 0
        t = time.perf_counter()
        for _ in range(args.steps):
            a = actions[rng.integers(len(actions))]
            for _ in range(rng.integers(2, 5)):
                ale.act(a)
                frames += 1
            ale.getScreenRGB(screen)
            if ale.game_over():
                ale.reset_game()
        return frames / (time.perf_counter() - t)

    return run


def saac_env(args: Args) -> Callable[[], float]:
    env = gym.make(f"saac/{rom_id_to_name(args.game)}-v0")
    n = env.action_space.n

    def run() -> float:
        env.reset(seed=args.seed)
        rng = np.random.default_rng(args.seed)
        frames = 0
        t = time.perf_counter()
        for _ in range(args.steps):
            _, _, term, trunc, info = env.step(int(rng.integers(n)))
            frames += info["skip"]
            if term or trunc:
                env.reset()
        return frames / (time.perf_counter() - t)

    return run


class PythonPipeline:
    """What a user assembles without saac: gymnasium's AtariEnv + cv2 + a numpy normaliser."""

    def __init__(self, game: str, seed: int) -> None:
        self.env = AtariEnv(game, frameskip=(2, 5), repeat_action_probability=0.0, obs_type="rgb")
        self.top, self.bottom = facts(game).rows
        self.alpha, self.mean, self.std, self.n = 0.9999, 0.0, 0.0, 0
        self.env.reset(seed=seed)

    def obs(self, frame: np.ndarray) -> np.ndarray:
        x = cv2.resize(frame[self.top : self.bottom], (80, 80), interpolation=cv2.INTER_AREA)
        x = x.astype(np.float32) / 255.0
        self.n += 1
        self.mean = self.mean * self.alpha + x.mean() * (1 - self.alpha)
        self.std = self.std * self.alpha + x.std() * (1 - self.alpha)
        corr = 1 - self.alpha**self.n
        x = (x - self.mean / corr) / (self.std / corr + 1e-8)
        return np.ascontiguousarray(x.transpose(2, 0, 1))


def python_pipeline(args: Args) -> Callable[[], float]:
    p = PythonPipeline(args.game, args.seed)
    n = p.env.action_space.n

    def run() -> float:
        p.obs(p.env.reset(seed=args.seed)[0])
        rng = np.random.default_rng(args.seed)
        frames = 0
        t = time.perf_counter()
        for _ in range(args.steps):
            before = p.env.ale.getEpisodeFrameNumber()
            frame, _, term, trunc, _ = p.env.step(int(rng.integers(n)))
            p.obs(frame)
            frames += p.env.ale.getEpisodeFrameNumber() - before
            if term or trunc:
                frame, _ = p.env.reset()
        return frames / (time.perf_counter() - t)

    return run


def vector_env(args: Args) -> Callable[[], float]:
    from ale_py.vector_env import AtariVectorEnv

    env = AtariVectorEnv(args.game, num_envs=1, frameskip=3, num_threads=1, noop_max=0, stack_num=1)
    n = env.single_action_space.n

    def run() -> float:
        env.reset(seed=args.seed)
        rng = np.random.default_rng(args.seed)
        t = time.perf_counter()
        for _ in range(args.steps):
            env.step(rng.integers(n, size=1))
        return args.steps * 3 / (time.perf_counter() - t)

    return run


def kernel_rows(args: Args) -> tuple[float, float, float]:
    """Microseconds per frame, same screens, crop and fixed normalisation: saac's kernel on the
    emulator's palette indices (what the env does), on RGB frames (what CropResize does), and
    cv2 + numpy on the RGB frames."""
    ale = ALEInterface()
    ale.setLoggerMode(LoggerMode.Error)
    ale.setInt("random_seed", args.seed)
    ale.loadROM(roms.get_rom_path(args.game))
    actions = ale.getMinimalActionSet()
    rng = np.random.default_rng(args.seed)
    palette = _core.Palette()
    indexed, rgbs = [], []
    for _ in range(64):
        for _ in range(4):
            ale.act(actions[rng.integers(len(actions))])
        indexed.append(ale.getScreen())
        rgbs.append(ale.getScreenRGB())
        palette.learn(indexed[-1], rgbs[-1])
    top, bottom = facts(args.game).rows
    mean = np.array(facts("seaquest").mean, np.float32)
    std = np.array(facts("seaquest").std, np.float32)
    pre = _core.FramePreprocessor((210, 160), (top, bottom, 0, 160), (80, 80), "rgb", "fixed", mean.tolist(), std.tolist())

    def cv2_numpy(f: np.ndarray) -> np.ndarray:
        x = cv2.resize(f[top:bottom], (80, 80), interpolation=cv2.INTER_AREA).astype(np.float32) / 255.0
        return np.ascontiguousarray(((x - mean) / std).transpose(2, 0, 1))

    def per_frame(fn: Callable[[int], np.ndarray]) -> float:
        best = np.inf
        for _ in range(args.rounds):
            t = time.perf_counter()
            for i in range(args.kernel_frames):
                fn(i % len(rgbs))
            best = min(best, (time.perf_counter() - t) / args.kernel_frames * 1e6)
        return best

    tol = 1.0 / 255 / std.min()  # one grey level
    np.testing.assert_allclose(pre(rgbs[5]), cv2_numpy(rgbs[5]), atol=tol)
    np.testing.assert_allclose(pre.process_indexed(indexed[5], palette), cv2_numpy(rgbs[5]), atol=tol)
    return (
        per_frame(lambda i: pre.process_indexed(indexed[i], palette)),
        per_frame(lambda i: pre(rgbs[i])),
        per_frame(lambda i: cv2_numpy(rgbs[i])),
    )


def subproc_rows(args: Args, grouped: bool = False) -> tuple[float, float]:
    """Frames/s with 1 and 2 worker processes: SB3's SubprocVecEnv (one env per worker), or
    saac's GroupedSubprocVecEnv with 8 envs per worker."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    out = []
    for workers in (1, 2):
        n_envs = 8 * workers if grouped else workers
        kw = (
            {"vec_env_cls": saac.GroupedSubprocVecEnv, "vec_env_kwargs": {"n_workers": workers}}
            if grouped
            else {"vec_env_cls": SubprocVecEnv}
        )
        venv = make_vec_env(f"saac:saac/{rom_id_to_name(args.game)}-v0", n_envs=n_envs, seed=args.seed, **kw)
        venv.reset()
        rng = np.random.default_rng(args.seed)
        n = venv.action_space.n
        best = 0.0
        for _ in range(args.rounds):
            frames = 0
            t = time.perf_counter()
            for _ in range(args.vec_steps // (8 if grouped else 1)):
                _, _, _, infos = venv.step(rng.integers(n, size=n_envs))
                frames += sum(i["skip"] for i in infos)
            best = max(best, frames / (time.perf_counter() - t))
        venv.close()
        out.append(best)
    return out[0], out[1]


def main() -> None:
    args = parse_args()
    rows = {
        "(a) raw ALE act + getScreenRGB": raw_ale(args),
        "(b) saac/" + rom_id_to_name(args.game) + "-v0": saac_env(args),
        "(c) AtariEnv + cv2 + numpy normaliser": python_pipeline(args),
        "(d) ale-py AtariVectorEnv, 1 env, skip 3": vector_env(args),
    }
    best = {k: 0.0 for k in rows}
    for _ in range(args.rounds):
        for k, run in rows.items():
            best[k] = max(best[k], run())
    a, b, c, _ = best.values()
    print(f"\nEnvironment throughput, {args.game}, {args.steps} steps x {args.rounds} rounds (best round)")
    print(f"{'row':<44} {'frames/s':>10} {'vs (a)':>8}")
    for k, v in best.items():
        print(f"{k:<44} {v:>10.0f} {v / a:>8.2f}")
    k_us, k_rgb_us, cv_us = kernel_rows(args)
    one, two = subproc_rows(args)
    g_one, g_two = subproc_rows(args, grouped=True)
    print(f"\n{'ratio':<44} {'measured':>10} {'goal':>8}")
    for name, value, goal in [
        ("(b) / (a)  saac vs the emulator's limit", b / a, 0.95),
        ("(b) / (c)  saac vs the Python pipeline", b / c, 1.3),
        (f"kernel on ALE indices {k_us:.1f} us vs cv2+numpy {cv_us:.1f} us", cv_us / k_us, 3.0),
        (f"kernel on RGB frames {k_rgb_us:.1f} us vs cv2+numpy {cv_us:.1f} us", cv_us / k_rgb_us, 3.0),
        (f"SubprocVecEnv 2 workers {two:.0f} vs 1 worker {one:.0f} f/s", two / one, 1.8),
        (f"GroupedSubprocVecEnv 2x8 envs {g_two:.0f} vs 1x8 {g_one:.0f} f/s", g_two / g_one, 1.8),
    ]:
        mark = "ok" if value >= goal else "MISSED"
        print(f"{name:<60} {value:>6.2f} >= {goal:<4} {mark}")


if __name__ == "__main__":
    main()
