"""A vectorised env of several envs per worker process: ``n_envs`` envs over ``n_workers``
processes (SB3's SubprocVecEnv runs one process per env, which on a few cores costs more in
processes than it gains). Each worker's envs are a *step group* that can be stepped on its own,
so a rollout can step one group while the network computes the other's actions
(``saac.RecurrentA2C(..., async_rollout=True)``; EnvPool's async mode is the model)."""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Callable, Sequence
from multiprocessing import resource_tracker, shared_memory
from typing import Any, Protocol, runtime_checkable

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv
from stable_baselines3.common.vec_env.base_vec_env import CloudpickleWrapper, VecEnvIndices, VecEnvStepReturn


@runtime_checkable
class GroupSteppingVecEnv(Protocol):
    """A VecEnv whose envs form contiguous *step groups* that step independently of each other.

    ``step_groups`` lists each group's env indices (contiguous, in env order, covering all envs);
    ``step_async_group(g, actions)`` starts group ``g``'s step with one action per env of the group
    and returns at once; ``step_wait_group(g)`` returns that step's ``(obs, rewards, dones, infos)``
    for the group's envs, as ``step_wait`` does for all of them (auto-reset included). Each group
    has at most one step in flight; different groups may be in flight together.
    """

    num_envs: int

    @property
    def step_groups(self) -> list[range]: ...

    def step_async_group(self, group: int, actions: np.ndarray) -> None: ...

    def step_wait_group(self, group: int) -> VecEnvStepReturn: ...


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
    Each worker's envs are one step group (:class:`GroupSteppingVecEnv`): ``step_async_group`` /
    ``step_wait_group`` step one worker's envs while the others wait or step on their own.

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
        # forked workers must share this process's resource tracker: one of their own would unlink
        # the shared observations when the worker exits, before close() does
        resource_tracker.ensure_running()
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

    @property
    def step_groups(self) -> list[range]:
        """The env indices of each worker, in env order."""
        return [range(group[0], group[-1] + 1) for group in self.groups]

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

    def step_async_group(self, group: int, actions: np.ndarray) -> None:
        """Start the step of worker ``group``'s envs (``actions``: one per env of the group)."""
        envs = self._group(group)
        if len(actions) != len(envs):
            raise ValueError(f"step group {group} has {len(envs)} envs, got {len(actions)} actions")
        self.remotes[group].send(("step", actions))

    def step_wait_group(self, group: int) -> VecEnvStepReturn:
        """``(obs, rewards, dones, infos)`` of the step started by ``step_async_group(group, ...)``."""
        envs = self._group(group)
        obs, rews, dones, infos = self.remotes[group].recv()
        if self._obs is not None:
            obs = self._obs[envs.start : envs.stop].copy()  # the worker overwrites it at its next step
        return obs, rews, dones, infos

    def _group(self, group: int) -> range:
        if not isinstance(group, (int, np.integer)) or not 0 <= group < len(self.groups):
            raise ValueError(f"group must be an int in [0, {len(self.groups)}), got {group!r}")
        return self.step_groups[group]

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


__all__ = ["GroupSteppingVecEnv", "GroupedSubprocVecEnv"]
