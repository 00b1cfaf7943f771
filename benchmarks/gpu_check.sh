#!/usr/bin/env bash
# The GPU readiness check, for a machine with one CUDA GPU; about 5 minutes at most.
#   1. tests/test_cuda.py: gradcheck of every Rust unit on CUDA tensors, noise drawn on the device,
#      every saac algorithm with device="cuda", the async rollout on CUDA equal to the synchronous one.
#   2. SA3C on saac/Seaquest-v0 with device="cuda": UPDATES updates (default 200) of N_ENVS envs
#      (default 64) x 20 steps with the async rollout, then a quarter as many synchronous ones;
#      prints frames/s and the env share of the time (the same steps of random actions, env alone).
#
#     bash benchmarks/gpu_check.sh [UPDATES] [N_ENVS]
set -euo pipefail
cd "$(dirname "$0")/.."
UPDATES="${1:-200}"
N_ENVS="${2:-64}"

python -c "import sys, torch; sys.exit(0 if torch.cuda.is_available() else 'gpu_check: torch sees no CUDA device')"
python -m pytest -q -p no:cacheprovider tests/test_cuda.py

# a file, not stdin: the env workers (forkserver) re-import the main module from its path
train="$(mktemp --suffix=.py)"
trap 'rm -f "$train"' EXIT
cat > "$train" <<'EOF'
import os
import sys
import time

import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env

import saac


class CountFrames(BaseCallback):
    """Emulated frames (each step skips 2..4) of the training steps."""

    def __init__(self) -> None:
        super().__init__()
        self.frames = 0

    def _on_step(self) -> bool:
        self.frames += sum(info["skip"] for info in self.locals["infos"])
        return True


def main() -> None:
    updates, n_envs, n_steps = int(sys.argv[1]), int(sys.argv[2]), 20
    workers = max(2, min(n_envs, 16, 2 * (((os.cpu_count() or 2) - 1) // 2)))  # an even count, a core left for the learner
    env = make_vec_env("saac:saac/Seaquest-v0", n_envs=n_envs, seed=0,
                       vec_env_cls=saac.GroupedSubprocVecEnv, vec_env_kwargs={"n_workers": workers})  # fmt: skip
    model = saac.RecurrentA2C("SA3C", env, n_steps=n_steps, seed=0, clip_reward=1.0, device="cuda", async_rollout=True)
    model.learn(n_envs * n_steps)  # warm-up: cuDNN autotuning, the optimiser state
    print(f"\nSA3C on saac/Seaquest-v0, {torch.cuda.get_device_name()}, {n_envs} envs on {workers} workers, t_max {n_steps}")
    print(f"{'run':<28} {'updates':>8} {'seconds':>8} {'steps/s':>9} {'frames/s':>9} {'env share':>10}")
    rng = np.random.default_rng(0)
    for name, n_updates, asynchronous in (("async rollout", updates, True), ("synchronous rollout", max(1, updates // 4), False)):
        model.async_rollout = asynchronous
        frames, steps = CountFrames(), n_updates * n_envs * n_steps
        torch.cuda.synchronize()
        t = time.perf_counter()
        model.learn(steps, callback=frames, reset_num_timesteps=False)
        torch.cuda.synchronize()
        train_s = time.perf_counter() - t
        t = time.perf_counter()
        for _ in range(n_updates * n_steps):
            env.step(rng.integers(env.action_space.n, size=n_envs))
        env_s = time.perf_counter() - t
        print(f"{name:<28} {n_updates:>8} {train_s:>8.1f} {steps / train_s:>9.0f} {frames.frames / train_s:>9.0f} {env_s / train_s:>9.0%}")
    print("(env share: the same steps of random actions, env alone, over the training time; "
          "the async rollout hides up to that share behind the network)")  # fmt: skip
    env.close()


if __name__ == "__main__":
    main()
EOF
python "$train" "$UPDATES" "$N_ENVS"
