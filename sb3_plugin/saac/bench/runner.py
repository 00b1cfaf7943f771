"""One protocol run (section 5.2, steps 1-3): train with periodic validation on a seed no
training env sees, keep the best checkpoint, test it on the test seeds; resumable. Runs of one
(env, model) may train together as one batched network (:func:`run_group`, ``saac.group``),
each in its own folder as below.

Everything lands in the run's folder: ``state.json`` (the source of truth: progress, seeds, the
validation history, the checkpoint to resume from, the test scores, the DDPG family's
behaviour-action std at the start and the end of training, ``machines``: every distinct machine
that worked on the run, ``saac.bench.provenance.machine_identity``), ``metrics.csv`` (the
validation curve), ``test_scores.csv`` (scheme, seed, score), ``progress.json`` (frames, for the driver's progress bar), ``tb/``
(TensorBoard), ``checkpoints/`` (``last_<update>.zip``, ``best_<update>.zip``, ``update_<update>.zip``
at the probed checkpoints; for the off-policy models ``last_<update>.train.pkl`` beside the last one,
its training state: replay buffer, generators, episodes, ``saac.resume``; kept for the last
checkpoint only and removed when training ends), ``probes/`` (Fig. 4's value samples, Fig. 3's votes). Each file is
written whole to a temporary name and renamed, so a killed run leaves no half-written file;
``state.json`` names only checkpoints that are complete.
"""

from __future__ import annotations

import contextlib
import csv
import functools
import io
import json
import os
import random
import time
import zlib
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

import gymnasium as gym
import numpy as np
import torch
from filelock import FileLock, Timeout
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv, VecMonitor

from saac.bench.config import ProtocolConfig, policy_kwargs_of
from saac.bench.models import model_spec
from saac.bench.provenance import machine_identity
from saac.envs.minatar_vec import MinAtarVecEnv, is_minatar_id
from saac.eval.episodes import play, probe
from saac.eval.exploration import greedy_disagreement, random_action_states
from saac.eval.seeds import SeedPlan
from saac.randomness import forked_randomness
from saac.resume import ResumableEnv, ResumableMixin

METRICS_FIELDS = ("update", "frames", "val_mean", "val_std", "wall_s")
RUN_ADVICE = "the run's state is lost: delete its folder {dir} and call run again to train it anew"
"""What to do about a run whose ``state.json`` cannot be read."""
BEHAVIOUR_STATES = 64
"""States on which the behaviour-action std is measured at the start and the end of training."""


def row_solves(row: dict[str, Any], solve_at: float) -> bool:
    """Whether a validation row counts as solving: its ``solve_mean`` reached ``solve_at`` (a row
    written before the setting existed has none: its ``val_mean``, the old criterion, decides)."""
    mean = row["solve_mean"] if "solve_mean" in row else row["val_mean"]
    return mean is not None and mean >= solve_at


def env_slug(env_id: str) -> str:
    return env_id.replace(":", "-").replace("/", "-")


def run_dir(results: Path, env_id: str, model: str, run: int) -> Path:
    return Path(results) / "runs" / env_slug(env_id) / model / f"run{run}"


def write_atomic(path: Path, data: bytes | str | Callable[[IO[bytes]], None]) -> None:
    """Writes ``data`` (or what the callable writes into the file it is given, streamed) to a
    temporary name beside ``path``, then renames it into place."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    with open(tmp, "wb") as f:
        if callable(data):
            data(f)
        else:
            f.write(data.encode() if isinstance(data, str) else data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def write_json(path: Path, obj: Any) -> None:
    write_atomic(path, json.dumps(obj, indent=1))


def write_npz(path: Path, **arrays: Any) -> None:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    write_atomic(path, buf.getvalue())


class UnreadableFile(json.JSONDecodeError):
    """A protocol file that is not valid JSON (cut short by a full disk, edited by hand): the
    message names the file and what to do (``advice``)."""

    def __init__(self, path: str | Path, error: json.JSONDecodeError, advice: str = "") -> None:
        super().__init__(error.msg, error.doc, error.pos)
        self.path, self.error, self.advice = str(path), error, advice

    def __reduce__(self) -> tuple[Any, ...]:  # crosses process boundaries (Ray) with its arguments
        return (type(self), (self.path, self.error, self.advice))

    def __str__(self) -> str:
        return f"{self.path} is not valid JSON ({self.error}){'; ' + self.advice if self.advice else ''}"


def read_json(path: Path, advice: str = "") -> Any:
    """The JSON in ``path``; :class:`UnreadableFile` (a ``json.JSONDecodeError``) naming the file
    and ``advice`` when it is not valid JSON."""
    with open(path) as f:
        text = f.read()
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise UnreadableFile(path, e, advice) from None


def make_env(env_id: str, env_kwargs: dict[str, Any], resumable: bool = False) -> gym.Env:
    """Module-level so subprocess workers import saac (and its registrations) by reference.
    ``resumable``: wrapped in ``saac.resume.ResumableEnv`` (a training env, whose episode a
    resumed run redraws)."""
    import saac  # noqa: F401

    env = gym.make(env_id, **env_kwargs)
    return ResumableEnv(env) if resumable else env


def variance_points(total_updates: int, n: int) -> list[int]:
    """``n`` evenly spaced updates from 0 to ``total_updates``, both ends included."""
    if n <= 0:
        return []
    if n == 1:
        return [total_updates]
    return sorted({round(k * total_updates / (n - 1)) for k in range(n)})


def _seed_draws(*key: Any) -> None:
    """Seeds torch's, numpy's and python's generators from ``key`` (the test phase's cells: the
    noise of a sampled scheme then depends on the cell alone, not on what ran before it in the
    process; the test phase runs inside ``forked_randomness``, so training's draws are untouched)."""
    seed = zlib.crc32(repr(key).encode())
    torch.manual_seed(seed)
    np.random.seed(seed)
    random.seed(seed)


class ProtocolCallback(BaseCallback):
    """Validates every ``val_every`` updates (and at update 0), probes the value variance at the
    chosen checkpoints, and writes the progress file about once a second."""

    def __init__(self, run: ProtocolRun) -> None:
        super().__init__()
        self.run = run
        self._last_progress = 0.0

    def reads_model(self, event: str) -> bool:
        """Whether ``event`` reads the model's parameters or draws (``saac.group`` then writes the
        run's parameters into its model and makes its generators the global ones first): only a
        rollout start at which the run validates or probes."""
        if event != "on_rollout_start":
            return False
        updates = self.run.updates_of(self.model)
        return self.run.probes_at(updates) or self.run.validates_at(updates)

    def _on_rollout_start(self) -> None:
        self.run.at_update(self.model)

    def _on_step(self) -> bool:
        now = time.monotonic()
        if now - self._last_progress > 1.0:
            self._last_progress = now
            self.run.write_progress(self.model.num_timesteps)
        return not self.run.solved_and_stopping


class _WholeBudget(BaseCallback):
    """Keeps an off-policy model's progress (SB3's ``_total_timesteps``: its epsilon schedule, a
    learning-rate schedule) measured against the whole budget in a ``learn`` call that stops
    short of it; the on-policy models' progress moves only their learning rate, a constant in the
    protocol."""

    def __init__(self, frames: int) -> None:
        super().__init__()
        self.frames = frames

    def _on_training_start(self) -> None:
        self.model._total_timesteps = self.frames

    def _on_step(self) -> bool:
        return True


class ProtocolRun:
    """Train, validate and test one (env, model, run index) of a protocol in ``directory``."""

    def __init__(self, cfg: ProtocolConfig, env_id: str, model: str, run: int, directory: Path,
                 vec_env: str = "dummy", workers: int = 2, device: str = "cpu") -> None:  # fmt: skip
        # the env's own budget and solve threshold (env_frames, env_solve_at) in place of the common ones
        self.cfg, self.env_id, self.spec, self.run = cfg.for_env(env_id), env_id, model_spec(model), run
        self.dir = Path(directory)
        self.vec_env, self.workers, self.device = vec_env, workers, device
        self.seeds = SeedPlan(cfg.seed, cfg.n_envs, cfg.test_seeds)
        self.state: dict[str, Any] = {}
        self._eval_env: gym.Env | None = None
        self._probe_at: set[int] = set()
        self._t0 = time.monotonic()
        self._wall0 = 0.0
        self._lock: FileLock | None = None

    # --- files ----------------------------------------------------------------------------
    @property
    def state_path(self) -> Path:
        return self.dir / "state.json"

    def load_state(self) -> dict[str, Any]:
        if self.state_path.exists():
            return read_json(self.state_path, RUN_ADVICE.format(dir=self.dir))
        return {
            "env": self.env_id, "model": self.spec.name, "run": self.run, "status": "training",
            "train_seeds": self.seeds.training(self.run), "validation_seed": self.seeds.validation,
            "test_seeds": self.seeds.test, "total_updates": self.cfg.total_updates, "total_frames": self.cfg.total_frames,
            "updates": 0, "frames": 0, "wall_s": 0.0, "checkpoint": None, "best": None, "history": [],
            "probed": [], "tests": {}, "resumes": 0, "solved": None, "machines": [],
        }  # fmt: skip

    def record_machine(self) -> None:
        """Adds this machine (``machine_identity``) to the run's ``machines`` unless it is there
        (a run resumed elsewhere lists both; one written before they were recorded starts the list)."""
        machine = machine_identity()
        machines = self.state.setdefault("machines", [])
        if machine not in machines:
            machines.append(machine)

    def save_state(self) -> None:
        self.state["wall_s"] = self._wall0 + (time.monotonic() - self._t0)
        write_json(self.state_path, self.state)
        buf = io.StringIO()
        w = csv.DictWriter(buf, METRICS_FIELDS)
        w.writeheader()
        for row in self.state["history"]:
            w.writerow({k: row[k] for k in METRICS_FIELDS})
        write_atomic(self.dir / "metrics.csv", buf.getvalue())
        if self.state["tests"]:
            rows = ["scheme,seed,score", *(f"{name},{seed},{score!r}" for name, scores in self.state["tests"].items()
                                           for seed, score in zip(self.state["test_seeds"], scores))]  # fmt: skip
            write_atomic(self.dir / "test_scores.csv", "\n".join(rows) + "\n")

    def write_progress(self, frames: int) -> None:
        last = self.state["history"][-1]["val_mean"] if self.state.get("history") else None
        write_json(
            self.dir / "progress.json",
            {"frames": int(frames), "total": self.cfg.total_frames, "val": last, "status": self.state.get("status")},
        )

    def save_model(self, model: Any, name: str) -> str:
        buf = io.BytesIO()
        model.save(buf)
        write_atomic(self.dir / "checkpoints" / name, buf.getvalue())
        return f"checkpoints/{name}"

    def save_training_state(self, model: Any, name: str) -> str | None:
        """The training state beside the last checkpoint (``saac.resume``: the generators, the
        envs, the last observations, an off-policy model's replay buffer), streamed to disk; None
        for a model without one."""
        if not isinstance(model, ResumableMixin):
            return None
        write_atomic(self.dir / "checkpoints" / name, model.save_training_state)
        return f"checkpoints/{name}"

    # --- models ---------------------------------------------------------------------------
    def algo_class(self) -> type[Any]:
        """The saac algorithm class of this model (the families' constructors take different keywords)."""
        from saac import algos  # late: the algorithms import what the bench's modules need

        return getattr(algos, self.spec.algo)

    @property
    def frames_per_update(self) -> int:
        """Env steps of one iteration: one rollout (on-policy) or one collection phase (off-policy)."""
        return self.cfg.n_envs * self.cfg.n_steps

    def updates_of(self, model: Any) -> int:
        return int(model.num_timesteps) // self.frames_per_update

    @property
    def solved_and_stopping(self) -> bool:
        return bool(self.cfg.stop_when_solved and self.state.get("solved") is not None)

    def policy_kwargs(self) -> dict[str, Any]:
        return policy_kwargs_of(self.cfg, self.spec, self.env_id)

    def make_train_env(self) -> VecEnv:
        if is_minatar_id(self.env_id) and self.cfg.env_kwargs.get("backend", "native") == "native":
            # the MinAtar games step in one native call (its infos carry Monitor's episode stats already)
            kwargs = {k: v for k, v in self.cfg.env_kwargs.items() if k != "backend"}
            return MinAtarVecEnv(self.env_id, self.cfg.n_envs, **kwargs)
        # a partial of the module-level make_env: the workers get the id and kwargs, not this Run
        fns: list[Callable[[], gym.Env]] = [
            functools.partial(make_env, self.env_id, self.cfg.env_kwargs, True) for _ in range(self.cfg.n_envs)
        ]
        if self.vec_env == "dummy":
            env: VecEnv = DummyVecEnv(fns)
        elif self.vec_env == "subproc":
            env = SubprocVecEnv(fns)
        else:
            from saac.envs.vec import GroupedSubprocVecEnv

            env = GroupedSubprocVecEnv(fns, n_workers=min(self.workers, self.cfg.n_envs))
        return VecMonitor(env)

    def new_model(self, env: VecEnv) -> Any:
        c = self.cfg
        if self.spec.ddpg_family:
            extra: dict[str, Any] = {"defaults": c.ddpg_defaults} if self.spec.algo == "DDPG" else {}
            if c.critic_learning_rate is not None:
                extra["critic_learning_rate"] = c.critic_learning_rate
            return self.algo_class()(
                self.spec.policy, env, learning_rate=c.learning_rate, buffer_size=c.buffer_size, learning_starts=c.learning_starts,
                batch_size=c.batch_size, tau=c.tau, gamma=c.gamma, train_freq=(c.n_steps, "step"), gradient_steps=c.gradient_steps,
                policy_kwargs=self.policy_kwargs(), tensorboard_log=str(self.dir / "tb"), seed=self.seeds.train_seed(self.run),
                device=self.device, **extra,
            )  # fmt: skip
        if self.spec.value_based:  # the DQN family: SB3's or MinAtar's settings (dqn_defaults) for what is not set here
            return self.algo_class()(
                self.spec.policy, env, defaults=c.dqn_defaults, learning_rate=c.learning_rate, buffer_size=c.buffer_size,
                learning_starts=c.learning_starts, batch_size=c.batch_size, gamma=c.gamma, train_freq=(c.n_steps, "step"),
                gradient_steps=c.gradient_steps, policy_kwargs=self.policy_kwargs(), tensorboard_log=str(self.dir / "tb"),
                seed=self.seeds.train_seed(self.run), device=self.device,
            )  # fmt: skip
        common = dict(
            learning_rate=c.learning_rate, n_steps=c.n_steps, gamma=c.gamma, gae_lambda=c.gae_lambda, ent_coef=c.ent_coef,
            policy_kwargs=self.policy_kwargs(), tensorboard_log=str(self.dir / "tb"), seed=self.seeds.train_seed(self.run),
            device=self.device,
        )  # fmt: skip
        if self.spec.recurrent:
            return self.algo_class()(
                self.spec.policy, env, vf_coef=c.vf_coef, max_grad_norm=c.max_grad_norm, clip_reward=c.clip_reward,
                loss_norm=c.loss_norm, **common,
            )  # fmt: skip
        if self.spec.acer_family:  # its replay buffer (transitions) fills from learning_starts on
            common.pop("gae_lambda")
            decay = {"constant": None, "linear": c.total_frames}  # a linear decay to 0 over the whole budget
            if c.lr_schedule not in decay:
                raise ValueError(f"lr_schedule must be one of {tuple(decay)}, got {c.lr_schedule!r}")
            return self.algo_class()(
                self.spec.policy, env, max_grad_norm=c.max_grad_norm, buffer_size=c.buffer_size, replay_start=c.learning_starts,
                replay_ratio=c.replay_ratio, replay_noise=c.replay_noise, lr_decay_steps=decay[c.lr_schedule], **common,
            )  # fmt: skip
        return self.algo_class()(self.spec.policy, env, **common)

    def load_model(self, rel: str, env: VecEnv | None) -> Any:
        model = self.algo_class().load(self.dir / rel, env=env, device=self.device, tensorboard_log=str(self.dir / "tb"))
        model._last_obs = None  # a fresh env: learn() resets it from the run's training seeds
        return model

    def resume_training_state(self, model: Any) -> None:
        """A model resumes with the training state saved beside its checkpoint (then it trains
        on as the uninterrupted run; ``saac.resume`` says when exactly); a folder written before
        these existed resumes as then (an empty replay buffer, fresh envs), and says so."""
        if not isinstance(model, ResumableMixin):
            return
        rel = self.state.get("training_state")
        for leftover in (self.dir / "checkpoints").glob("*.train.pkl"):  # a kill between a save and its clean-up
            if f"checkpoints/{leftover.name}" != rel:
                leftover.unlink()
        if rel is None or not (self.dir / rel).exists():
            empty = "; the replay buffer starts empty" if hasattr(model, "replay_buffer") else ""
            print(f"{self.env_id} {self.spec.name} run {self.run}: resumed from {self.state['checkpoint']} without a training "
                  f"state (written before saac saved one): the envs start afresh{empty}", flush=True)  # fmt: skip
            return
        restarted = model.load_training_state(self.dir / rel)
        if restarted.any():
            print(f"{self.env_id} {self.spec.name} run {self.run}: resumed from {self.state['checkpoint']}; the episodes of "
                  f"env(s) {np.flatnonzero(restarted).tolist()} were under way and start anew", flush=True)  # fmt: skip

    @property
    def eval_env(self) -> gym.Env:
        if self._eval_env is None:
            self._eval_env = make_env(self.env_id, self.cfg.env_kwargs)
        return self._eval_env

    # --- training -----------------------------------------------------------------------------
    def validate(self, model: Any, updates: int) -> None:
        c = self.cfg
        scheme = c.val_scheme if self.spec.stochastic_activation else "map"  # the others act the same under every scheme
        with forked_randomness(model):  # measured on its own env and generators: training goes on as without it
            scores = play(model, self.eval_env, self.seeds.validation, c.val_episodes, scheme, c.max_eval_steps)
            row: dict[str, Any] = {"update": updates, "frames": int(model.num_timesteps), "val_mean": float(np.mean(scores)),
                   "val_std": float(np.std(scores)), "wall_s": round(self._wall0 + time.monotonic() - self._t0, 2)}  # fmt: skip
            if self.spec.value_based:  # how often the behaviour action leaves the greedy one
                row["greedy_disagreement"] = greedy_disagreement(model, self.eval_env, self.seeds.validation, c.max_eval_steps)
            if c.solve_at is not None:
                row["solve_mean"] = self.solve_mean(model, scores)
        if c.solve_at is not None and self.state.get("solved") is None and row_solves(row, c.solve_at):
            self.state["solved"] = {"update": updates, "frames": row["frames"], "val_mean": row["val_mean"],
                                    "solve_mean": row["solve_mean"]}  # fmt: skip
        self.state["history"].append(row)
        model.logger.record("eval/validation_score", row["val_mean"])
        model.logger.dump(model.num_timesteps)
        # new files under new names first, then the state that names them, then the old files go (the
        # training state, its generators among it, is saved as training left them, outside the block above)
        stale = [self.state["checkpoint"], self.state.get("training_state")]
        self.state["checkpoint"] = self.save_model(model, f"last_{updates:08d}.zip")
        training_state = self.save_training_state(model, f"last_{updates:08d}.train.pkl")
        if training_state is not None:
            self.state["training_state"] = training_state
        best = self.state["best"]
        if best is None or row["val_mean"] >= best["val_mean"]:
            stale.append(best and best["checkpoint"])
            self.state["best"] = {
                "update": updates,
                "val_mean": row["val_mean"],
                "checkpoint": self.save_model(model, f"best_{updates:08d}.zip"),
            }
        self.state["updates"], self.state["frames"] = updates, int(model.num_timesteps)
        self.save_state()
        keep = {self.state["checkpoint"], self.state.get("training_state"), self.state["best"]["checkpoint"]}
        for old in stale:
            if old and old not in keep:
                (self.dir / old).unlink(missing_ok=True)
        self.write_progress(model.num_timesteps)

    @property
    def solve_episodes(self) -> int:
        """The episodes a solving validation averages (``solve_episodes``, else ``val_episodes``)."""
        return self.cfg.solve_episodes or self.cfg.val_episodes

    def solve_mean(self, model: Any, scores: list[float]) -> float | None:
        """The mean return of the first ``solve_episodes`` greedy episodes from the validation seed:
        the validation's own ``scores`` when there are enough; otherwise all of them are played,
        but only while the run has not solved and when the validation's mean reached ``solve_at``
        (None otherwise: not measured)."""
        c, n = self.cfg, self.solve_episodes
        if n <= len(scores):
            return float(np.mean(scores[:n]))
        assert c.solve_at is not None
        if self.state.get("solved") is not None or float(np.mean(scores)) < c.solve_at:
            return None
        # the same seed replays the validation's episodes first (a greedy policy, a seeded env), then n - len more
        return float(np.mean(play(model, self.eval_env, self.seeds.validation, n, "map", c.max_eval_steps)))

    def behaviour_states(self, n: int = BEHAVIOUR_STATES) -> np.ndarray:
        """``n`` states of the validation env under uniformly random actions from the validation
        seed: the same states for every model and at every point of training."""
        return random_action_states(self.eval_env, n, self.seeds.validation)

    def record_behaviour_std(self, model: Any, when: str) -> None:
        """The DDPG family's behaviour-action std (``saac.eval.exploration``) on
        :meth:`behaviour_states`, kept in ``state["behaviour_action_std"][when]``."""
        if not self.spec.ddpg_family:
            return
        with forked_randomness(model):
            std = model.behaviour_action_std(self.behaviour_states(), seed=self.seeds.validation)
        self.state.setdefault("behaviour_action_std", {})[when] = std

    def probe_variance(self, model: Any, updates: int) -> None:
        c = self.cfg
        with forked_randomness(model):  # the samples leave training's generators and the policy as they were
            p = probe(
                model, self.eval_env, self.seeds.validation, c.variance_samples, c.variance_steps, "map", keep_obs=lambda t: False
            )
        write_npz(
            self.dir / "probes" / f"variance_{updates:08d}.npz",
            update=updates,
            values=p.values,
            variance=p.variance,
            rewards=p.rewards,
        )
        self.save_model(model, f"update_{updates:08d}.zip")
        self.state["probed"].append(updates)

    def probes_at(self, updates: int) -> bool:
        """Whether :meth:`at_update` probes the value variance at ``updates``."""
        return updates in self._probe_at and updates not in self.state["probed"]

    def validates_at(self, updates: int) -> bool:
        """Whether :meth:`at_update` validates at ``updates``."""
        history = self.state["history"]  # in update order: validated up to its last entry
        return (updates % self.cfg.val_every == 0 or updates >= self.cfg.total_updates) and (
            not history or history[-1]["update"] < updates
        )

    def at_update(self, model: Any) -> None:
        updates = self.updates_of(model)
        if self.probes_at(updates):
            self.probe_variance(model, updates)
        if self.validates_at(updates):
            self.validate(model, updates)

    def prepare(self) -> tuple[VecEnv, Any]:
        """The first step of :meth:`train`: the training envs and the model, new (its behaviour
        std at ``init`` recorded) or loaded from the run's last checkpoint with its training state
        (then the global generators are the run's: a new model seeds them from the run's seed, a
        loaded one's training state sets them)."""
        env = self.make_train_env()
        try:
            if self.state["checkpoint"]:
                model = self.load_model(self.state["checkpoint"], env)
                self.resume_training_state(model)
                self.state["resumes"] += 1
            else:
                model = self.new_model(env)
                self.record_behaviour_std(model, "init")
        except BaseException:
            env.close()
            raise
        c = self.cfg
        self._probe_at = set(variance_points(c.total_updates, c.variance_checkpoints)) if self.spec.probes else set()
        return env, model

    def trains_on(self, model: Any) -> bool:
        """Whether ``model`` has frames of the budget left to train (and has not solved and stopped)."""
        return self.cfg.total_frames - int(model.num_timesteps) > 0 and not self.solved_and_stopping

    def train_alone(self, model: Any, until: int | None = None) -> None:
        """Trains ``model`` on (``learn`` with :class:`ProtocolCallback`) up to the budget, or up
        to ``until`` frames (a group's catch-up; the model's schedules still see the whole budget,
        as in one ``learn`` call up to it)."""
        target = self.cfg.total_frames if until is None else min(until, self.cfg.total_frames)
        if target <= int(model.num_timesteps) or self.solved_and_stopping:
            return
        callback: BaseCallback = ProtocolCallback(self)
        if until is not None:
            callback = CallbackList([callback, _WholeBudget(self.cfg.total_frames)])
        model.learn(target - int(model.num_timesteps), callback=callback, tb_log_name="train", reset_num_timesteps=False)

    def finish(self, model: Any, env: VecEnv) -> None:
        """The last step of :meth:`train`: the final model validated (and probed), the behaviour
        std at ``final`` recorded, the envs closed, the run's status set to testing and its
        training state removed (testing needs only the best checkpoint)."""
        try:
            self.at_update(model)  # the final model is validated (and probed) too
            self.record_behaviour_std(model, "final")
        finally:
            env.close()
        self.state["status"] = "testing"
        done_with = self.state.pop("training_state", None)
        self.save_state()
        if done_with:
            (self.dir / done_with).unlink(missing_ok=True)

    def train(self) -> None:
        """Trains the run alone: :meth:`prepare`, :meth:`train_alone`, :meth:`finish`."""
        env, model = self.prepare()
        try:
            self.train_alone(model)
        except BaseException:
            env.close()
            raise
        self.finish(model, env)

    # --- testing -------------------------------------------------------------------------------
    def schemes(self) -> list[str]:
        """Stochastic-activation models are tested under every scheme; the others act the same
        under all of them, so only MAP (mean weights for NoisyNet) is run."""
        return list(self.cfg.schemes) if self.spec.stochastic_activation else ["map"]

    def test(self) -> None:
        model = self.algo_class().load(self.dir / self.state["best"]["checkpoint"], device=self.device)
        with forked_randomness(model):  # whatever the process does next draws as without the tests
            self._test(model)
        self.state["status"] = "done"
        self.save_state()
        self.write_progress(self.state["frames"])

    def _test(self, model: Any) -> None:
        c = self.cfg
        for name in self.schemes():
            if name in self.state["tests"]:
                continue  # finished before a restart
            # one score per test seed (the mean of its episodes): mu_i +- sigma_i over the seeds
            scores = []
            for seed in self.seeds.test:
                _seed_draws("test", self.env_id, self.spec.name, self.run, name, seed)  # each cell its own draws
                scores.append(float(np.mean(play(model, self.eval_env, seed, c.test_episodes, name, c.max_eval_steps))))
            self.state["tests"][name] = scores
            self.save_state()
        if self.spec.value_based and "greedy_disagreement" not in self.state:  # on the tested checkpoint
            self.state["greedy_disagreement"] = greedy_disagreement(model, self.eval_env, self.seeds.test[0], c.max_eval_steps)
            self.save_state()
        wanted = c.vote_steps is not None or c.vote_states > 0
        if self.spec.probes and wanted and not (self.dir / "probes" / "votes.npz").exists():
            cut = c.max_eval_steps  # the probed episode is the first test episode: cut where the tests cut it
            _seed_draws("votes", self.env_id, self.spec.name, self.run, self.seeds.test[0])
            if c.vote_steps is not None:
                chosen = set(c.vote_steps)
                steps = 1 + max(chosen) if cut is None else min(1 + max(chosen), cut)
                p = probe(
                    model, self.eval_env, self.seeds.test[0], c.variance_samples, steps, "map", keep_obs=chosen.__contains__
                )
                states = np.asarray(sorted(t for t in chosen if t < len(p.actions)), dtype=int)
                obs = p.obs
            else:
                steps = c.variance_steps if cut is None else min(c.variance_steps, cut)
                p = probe(model, self.eval_env, self.seeds.test[0], c.variance_samples, steps, "map")
                states = np.unique(np.linspace(0, len(p.actions) - 1, c.vote_states).round().astype(int))
                obs = p.obs[states]
            write_npz(self.dir / "probes" / "votes.npz", states=states, obs=obs, votes=p.votes if p.votes is not None else np.zeros((0, 0)),
                      values=p.values, actions=p.actions, n_actions=int(getattr(self.eval_env.action_space, "n", 0)))  # fmt: skip

    def acquire(self) -> bool:
        """Locks the run's folder for this process; False (nothing locked) where another process
        works on it."""
        self.dir.mkdir(parents=True, exist_ok=True)
        self._lock = FileLock(str(self.dir / ".lock"))
        try:
            self._lock.acquire(timeout=0)
        except Timeout:
            self._lock = None
            return False
        return True

    def release(self) -> None:
        """Closes the validation env and unlocks the folder (:meth:`acquire`)."""
        if self._eval_env is not None:
            self._eval_env.close()
            self._eval_env = None
        if self._lock is not None:
            self._lock.release()
            self._lock = None

    def begin(self) -> None:
        """Reads the run's state (a new one where the folder has none), starts its wall clock and,
        while it has work left, records this machine and writes the state."""
        self.state = self.load_state()
        self._wall0 = float(self.state.get("wall_s", 0.0))
        self._t0 = time.monotonic()
        if self.state["status"] in ("training", "testing"):
            self.record_machine()
        if self.state["status"] == "training":
            self.save_state()

    def summary(self) -> dict[str, Any]:
        """What the driver reports of the run (``status="busy"`` for one another process holds)."""
        if not self.state:
            return {"env": self.env_id, "model": self.spec.name, "run": self.run, "status": "busy"}
        return {k: self.state.get(k) for k in ("env", "model", "run", "status", "best", "updates", "frames", "resumes", "solved")}

    def execute(self) -> dict[str, Any]:
        """Runs what is left of this run; returns its summary. Another process working on the
        same run folder makes this return ``status="busy"`` at once."""
        if not self.acquire():
            return self.summary()
        try:
            self.begin()
            if self.state["status"] == "training":
                self.train()
            if self.state["status"] == "testing":
                self.test()
            return self.summary()
        finally:
            self.release()


def execute_run(cfg: dict[str, Any], env_id: str, model: str, run: int, directory: str, vec_env: str = "dummy",
                workers: int = 2, threads: int = 1, device: str = "cpu") -> dict[str, Any]:  # fmt: skip
    """Entry point of a Ray task (plain arguments only)."""
    torch.set_num_threads(max(1, threads))
    return ProtocolRun(ProtocolConfig(**cfg), env_id, model, run, Path(directory), vec_env, workers, device).execute()


def groupable(model: str) -> bool:
    """Whether runs of ``model`` (a name of ``saac.bench.models.MODELS``) can train in a group:
    its algorithm is one of ``saac.group.ALGORITHMS`` (a built model's policy is checked too,
    ``saac.group.can_group``; one that cannot trains alone)."""
    from saac.group import ALGORITHMS

    return model_spec(model).algo in ALGORITHMS


def run_group(runs: list[ProtocolRun]) -> list[dict[str, Any]]:
    """Runs what is left of ``runs`` (of one env and model, each with its own folder) in this
    process, the training ones together as one batched network (``saac.group``); returns one
    summary per run, in order. A run another process works on is skipped (``status="busy"``), one
    at testing only tests, and each run's folder, state, validations, checkpoints and test scores
    are what the run would write alone (to float rounding: the group's batched products may sum in
    another order).

    Each training run resumes from its own last checkpoint, exactly as alone. Where they stand at
    different updates (a process killed between the runs' checkpoint saves at one validation),
    the runs behind first train alone up to the update of the one furthest on, so that the group
    goes on together from one common point. A run whose callback stops it (``stop_when_solved``)
    finishes as the others do."""
    with contextlib.ExitStack() as stack:
        held = []
        for r in runs:
            if r.acquire():
                stack.callback(r.release)
                r.begin()
                held.append(r)
        _train_together([r for r in held if r.state["status"] == "training"])
        for r in held:
            if r.state["status"] == "testing":
                r.test()
        return [r.summary() for r in runs]


def _train_together(runs: list[ProtocolRun]) -> None:
    """:func:`run_group`'s training: prepare each run (its generators captured right after), catch
    up the runs behind, learn together, then finish and test each with its own generators."""
    if not runs:
        return
    from saac.group import RunRandomness, can_group, group_for

    prepared: list[tuple[ProtocolRun, VecEnv, Any, Any]] = []
    finished: set[int] = set()
    try:
        for r in runs:
            env, model = r.prepare()
            prepared.append((r, env, model, RunRandomness.capture()))
        learners = [p for p in prepared if p[0].trains_on(p[2])]
        if learners and not all(can_group(model) for _, _, model, _ in learners):
            print(f"{runs[0].env_id} {runs[0].spec.name}: cannot train in a group (saac.group); its runs train one "
                  "after another", flush=True)  # fmt: skip
            for r, _, model, rng in learners:
                with rng.active():
                    r.train_alone(model)
            learners = []
        furthest = max((int(model.num_timesteps) for _, _, model, _ in learners), default=0)
        for r, _, model, rng in learners:
            if int(model.num_timesteps) < furthest:  # catch-up: from its own checkpoint, alone
                with rng.active():
                    r.train_alone(model, until=furthest)
        learners = [p for p in learners if p[0].trains_on(p[2])]  # a run may have solved and stopped on its way
        if len(learners) == 1:
            r, _, model, rng = learners[0]
            with rng.active():
                r.train_alone(model)
        elif learners:
            together = [r.run for r, *_ in learners]
            for r, *_ in learners:  # status reads a run's cost as its group's wall time over the group's size
                r.state["group"] = together
                r.save_state()
            models = [model for _, _, model, _ in learners]
            remaining = learners[0][0].cfg.total_frames - int(models[0].num_timesteps)  # SB3's: the frames still to train
            group_for(models, [rng for *_, rng in learners]).learn(
                remaining, callbacks=[ProtocolCallback(r) for r, *_ in learners], tb_log_name="train", reset_num_timesteps=False
            )
        for i, (r, env, model, rng) in enumerate(prepared):
            finished.add(i)  # finish closes its envs, whatever happens
            with rng.active():
                r.finish(model, env)
                r.test()
    finally:
        for i, (_, env, _, _) in enumerate(prepared):
            if i not in finished:
                env.close()


def execute_group(cfg: dict[str, Any], env_id: str, model: str, runs: list[int], directories: list[str], vec_env: str = "dummy",
                  workers: int = 2, threads: int = 1, device: str = "cpu") -> list[dict[str, Any]]:  # fmt: skip
    """Entry point of a Ray task training ``runs`` of one (env, model) together (:func:`run_group`;
    plain arguments only): one summary per run."""
    torch.set_num_threads(max(1, threads))
    config = ProtocolConfig(**cfg)
    return run_group(
        [ProtocolRun(config, env_id, model, r, Path(d), vec_env, workers, device) for r, d in zip(runs, directories, strict=True)]
    )


__all__ = [
    "BEHAVIOUR_STATES",
    "RUN_ADVICE",
    "ProtocolRun",
    "UnreadableFile",
    "env_slug",
    "execute_group",
    "execute_run",
    "groupable",
    "read_json",
    "row_solves",
    "run_dir",
    "run_group",
    "variance_points",
]
