"""A vectorised env of several envs per worker process: ``n_envs`` envs over ``n_workers``
processes (SB3's SubprocVecEnv runs one process per env, which on a few cores costs more in
processes than it gains)."""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Callable, Sequence
from multiprocessing import shared_memory
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv
from stable_baselines3.common.vec_env.base_vec_env import CloudpickleWrapper, VecEnvIndices


def _worker(remote: Any, parent: Any, fns: CloudpickleWrapper) -> None:
    parent.close()
    venv = DummyVecEnv(fns.var)
    shm: shared_memory.SharedMemory | None = None
    out: np.ndarray | None = None
    try:
        while True:
            cmd, data = remote.recv()
            if cmd == "attach":
                # observations go through shared memory; the pipe carries rewards, dones, infos
                name, offset, shape, dtype = data
                shm = shared_memory.SharedMemory(name=name)
                out = np.ndarray(shape, dtype=dtype, buffer=shm.buf, offset=offset)
                remote.send(True)
            elif cmd == "step":
                venv.step_async(data)
                obs, rews, dones, infos = venv.step_wait()
                if out is not None:
                    out[...] = obs
                remote.send((None if out is not None else obs, rews, dones, infos))
            elif cmd == "reset":
                seeds, options = data
                venv._seeds = list(seeds)
                venv._options = list(options)
                remote.send((venv.reset(), venv.reset_infos))
            elif cmd == "call":
                name, args, kwargs = data
                remote.send(getattr(venv, name)(*args, **kwargs))
            elif cmd == "close":
                venv.close()
                remote.close()
                break
    except (KeyboardInterrupt, EOFError):
        pass
    finally:
        out = None
        if shm is not None:
            shm.close()


class GroupedSubprocVecEnv(VecEnv):
    """``n_workers`` processes, each stepping its share of the envs in a ``DummyVecEnv``; Box
    observations come back through shared memory, so the pipes carry only rewards and infos.

    :param env_fns: one callable per env (as for SB3's vec envs).
    :param n_workers: worker processes; the envs are split into contiguous groups.
    :param start_method: multiprocessing start method (default ``forkserver`` where available).
    """

    def __init__(self, env_fns: Sequence[Callable[[], gym.Env]], n_workers: int = 2, start_method: str | None = None) -> None:
        n = len(env_fns)
        if not isinstance(n_workers, int) or not 1 <= n_workers <= n:
            raise ValueError(f"n_workers must be an int in [1, {n}], got {n_workers!r}")
        bounds = np.linspace(0, n, n_workers + 1).astype(int)
        self.groups = [list(range(bounds[i], bounds[i + 1])) for i in range(n_workers)]
        ctx = mp.get_context(start_method or ("forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn"))
        self.remotes, self.processes = [], []
        for group in self.groups:
            remote, work = ctx.Pipe()
            # typeshed's BaseContext lacks Process, which every concrete context has (as in SB3's SubprocVecEnv)
            p = ctx.Process(target=_worker, args=(work, remote, CloudpickleWrapper([env_fns[i] for i in group])), daemon=True)  # type: ignore[attr-defined]
            p.start()
            work.close()
            self.remotes.append(remote)
            self.processes.append(p)
        self.remotes[0].send(("call", ("get_attr", ("observation_space",), {})))
        obs_space = self.remotes[0].recv()[0]
        self.remotes[0].send(("call", ("get_attr", ("action_space",), {})))
        act_space = self.remotes[0].recv()[0]
        super().__init__(n, obs_space, act_space)
        self.closed = False
        self._shm: shared_memory.SharedMemory | None = None
        self._obs: np.ndarray | None = None
        if isinstance(obs_space, gym.spaces.Box):
            shape, dtype = (n, *obs_space.shape), np.dtype(obs_space.dtype)
            self._shm = shared_memory.SharedMemory(create=True, size=max(1, int(np.prod(shape)) * dtype.itemsize))
            self._obs = np.ndarray(shape, dtype=dtype, buffer=self._shm.buf)
            per_env = int(np.prod(obs_space.shape)) * dtype.itemsize
            for remote, group in zip(self.remotes, self.groups):
                remote.send(("attach", (self._shm.name, group[0] * per_env, (len(group), *obs_space.shape), dtype)))
            for remote in self.remotes:
                remote.recv()

    def step_async(self, actions: np.ndarray) -> None:
        for remote, group in zip(self.remotes, self.groups):
            remote.send(("step", actions[group[0] : group[-1] + 1]))

    def step_wait(self) -> Any:
        results = [remote.recv() for remote in self.remotes]
        obs = self._obs.copy() if self._obs is not None else np.concatenate([r[0] for r in results])
        rews = np.concatenate([r[1] for r in results])
        dones = np.concatenate([r[2] for r in results])
        infos = [info for r in results for info in r[3]]
        return obs, rews, dones, infos

    def reset(self) -> np.ndarray:
        for remote, group in zip(self.remotes, self.groups):
            remote.send(("reset", ([self._seeds[i] for i in group], [self._options[i] for i in group])))
        results = [remote.recv() for remote in self.remotes]
        self.reset_infos = [info for r in results for info in r[1]]
        self._reset_seeds()
        self._reset_options()
        return np.concatenate([r[0] for r in results])

    def close(self) -> None:
        if self.closed:
            return
        for remote in self.remotes:
            remote.send(("close", None))
        for p in self.processes:
            p.join()
        if self._shm is not None:
            self._obs = None
            self._shm.close()
            self._shm.unlink()
        self.closed = True

    def _call(self, indices: VecEnvIndices, name: str, *args: Any, **kwargs: Any) -> list[Any]:
        wanted = list(self._get_indices(indices))
        out = []
        for remote, group in zip(self.remotes, self.groups):
            local = [i - group[0] for i in wanted if i in group]
            if local:
                remote.send(("call", (name, args, {**kwargs, "indices": local})))
                out.extend(remote.recv())
        return out

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return self._call(indices, "get_attr", attr_name)

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        self._call(indices, "set_attr", attr_name, value)

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any) -> list[Any]:
        return self._call(indices, "env_method", method_name, *method_args, **method_kwargs)

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return self._call(indices, "env_is_wrapped", wrapper_class)
