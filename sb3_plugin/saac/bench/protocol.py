"""The driver of ``saac.bench run``: checks the config, claims the results folder, and runs
every (env, model, run) as a Ray task (an embedded local Ray unless an address is given; with
``group`` > 1, up to that many runs of one (env, model) in one task, trained together), showing
the frames done and the latest validation scores."""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import warnings
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from filelock import FileLock

from saac import validation
from saac.bench.config import ProtocolConfig, validate
from saac.bench.config.schema import read_by
from saac.bench.models import settings_families
from saac.bench.provenance import OtherCodeWarning, code_identity, describe, same_code
from saac.bench.runner import execute_group, execute_run, groupable, read_json, run_dir, write_atomic, write_json
from saac.eval.aggregate import RANDOM_SCORES, counted_runs

EXECUTORS = ("ray", "inline")
VEC_ENVS = ("dummy", "subproc", "grouped")


@dataclass
class RunOptions:
    """How runs execute; none of it changes their results."""

    executor: str = "ray"
    """'ray' (each run a Ray task) or 'inline' (one after another in this process)."""
    address: str | None = None
    """Ray cluster to join; none starts an embedded local Ray."""
    num_cpus: int | None = None
    """CPUs of the embedded local Ray (default: all)."""
    cpus_per_run: float = 1.0
    """Ray CPUs per run (torch threads = its integer part, at least 1)."""
    gpus_per_run: float = 0.0
    """Ray GPUs per run (the run then trains on cuda)."""
    vec_env: str = "dummy"
    """training VecEnv: 'dummy' (in-process), 'subproc' (SB3) or 'grouped' (saac.GroupedSubprocVecEnv); MinAtar ids always train on saac.MinAtarVecEnv (one native call per step) unless env_kwargs set backend 'minatar'."""
    workers: int = 2
    """worker processes of the 'grouped' VecEnv."""
    progress: bool = True
    """show a progress bar."""
    group: int = 1
    """runs of one (env, model) trained together in one process as one batched network (saac.group; the DQN, QR-DQN and A3C-LSTM families, the others train one run per task); 1: each run alone. A run's results do not depend on it (to float rounding), so it is not part of the folder's identity."""


class ConfigMismatch(ValueError):
    """The results folder holds runs of other settings."""


CONFIG_ADVICE = (
    "it holds the folder's settings and its list of runs: restore it from a copy, or start another --results folder "
    "(the runs' own folders, runs/<env>/<model>/run<r>, are intact)"
)
"""What to do about a ``config.json`` that cannot be read."""


def read_config(results: Path) -> dict[str, Any]:
    """``<results>/config.json``, or an error naming it and what to do."""
    return read_json(Path(results) / "config.json", CONFIG_ADVICE)


def recorded_codes(saved: dict[str, Any]) -> list[dict[str, Any]]:
    """The code of every ``run`` call on a folder, in order (none for a folder written before
    saac recorded it)."""
    return list(saved.get("codes", []))


def _warn_other_code(results: Path, codes: list[dict[str, Any]], now: dict[str, Any], doing: str) -> None:
    if codes and any(same_code(now, c) for c in codes):
        return
    was = "; ".join(describe(c) for c in codes) if codes else describe(None)
    warnings.warn(
        f"results folder {str(results)!r} was written by {was}; this {doing} runs {describe(now)}, which may be other code",
        OtherCodeWarning,
        stacklevel=3,
    )


def _filled(identity: dict[str, Any]) -> dict[str, Any]:
    """A folder's stored settings, a setting added after the folder was written counting as its default there."""
    return {**json.loads(json.dumps(ProtocolConfig().identity())), **identity}


def _differing(a: dict[str, Any], b: dict[str, Any]) -> list[str]:
    """The settings whose values differ between two (filled) identities, sorted."""
    return sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))


def _folder_models(saved: dict[str, Any]) -> set[str]:
    return {str(m) for _, m, _ in saved.get("runs", [])}


def _identity_of(identity: dict[str, Any], models: Iterable[str]) -> dict[str, Any]:
    """A stored identity (``_filled``) as ``models`` see it: the protocol's settings and their
    families' algorithm settings (an A3C folder's DQN settings are not its identity; a folder
    written when every family's settings were stored reads as if written so)."""
    families = settings_families(models)
    return {k: v for k, v in _filled(identity).items() if read_by(k, families)}


def claim_results(cfg: ProtocolConfig, results: Path) -> None:
    """Writes ``config.json`` on first use; afterwards refuses other settings (the models, envs
    and number of runs may grow)."""
    results.mkdir(parents=True, exist_ok=True)
    with FileLock(str(results / ".config.lock")):
        path = results / "config.json"
        code = code_identity()
        saved = read_config(results) if path.exists() else {}
        # the settings of the models' families are the folder's identity; a family the folder has no run of brings its own
        identity = json.loads(json.dumps(cfg.identity(settings_families(set(cfg.models) | _folder_models(saved)))))
        if path.exists():
            old = _identity_of(saved.get("identity", {}), _folder_models(saved))
            diff = _differing(old, {k: v for k, v in identity.items() if k in old})
            if diff:
                detail = "; ".join(f"{k}: folder has {old.get(k)!r}, this call {identity.get(k)!r}" for k in diff)
                raise ConfigMismatch(
                    f"results folder {str(results)!r} holds runs of another config ({detail}); use another --results folder"
                )
            keys = {tuple(k) for k in saved.get("runs", [])}
            _warn_other_code(results, recorded_codes(saved), code, "call (resuming and adding runs)")
            saved["identity"] = {**saved.get("identity", {}), **identity}  # a new family's settings join the folder's
        else:
            saved, keys = {"identity": identity}, set()
        keys |= {(e, m, r) for e in cfg.envs for m in cfg.models for r in range(cfg.runs)}
        saved["runs"] = sorted(keys)
        codes = recorded_codes(saved)
        if code not in codes:
            saved["codes"] = [*codes, code]
        saved["last_call"] = dataclasses.asdict(cfg)
        write_json(path, saved)


def _saved_config(results: Path) -> dict[str, Any]:
    """``read_config`` of a folder that must be a results folder (a clear error where it has no config.json)."""
    if not (Path(results) / "config.json").exists():
        raise FileNotFoundError(f"{str(results)!r} is not a results folder of saac.bench (no config.json)")
    return read_config(results)


def load_config(results: Path) -> tuple[ProtocolConfig, list[tuple[str, str, int]]]:
    saved = _saved_config(results)
    last = saved.get("last_call", {})
    cfg = ProtocolConfig(**{**saved["identity"], **{k: last[k] for k in ("models", "envs", "runs") if k in last}})
    return cfg, [tuple(k) for k in saved.get("runs", [])]


def _status(directory: Path) -> str | None:
    try:
        return read_json(directory / "state.json").get("status")
    except (FileNotFoundError, json.JSONDecodeError):
        return None


@dataclass
class FolderStatus:
    """Where a results folder stands: per (env, model) the run ids done, training and not started,
    the finished runs' wall times and the frames still to train."""

    cells: dict[tuple[str, str], dict[str, list[int]]]
    walls: list[float]
    """wall seconds of every finished run (of a run trained in a group: the group's over its size)."""
    frames_left: int
    text: str


def folder_status(results: str | Path, parallel: int = 1) -> FolderStatus:
    """Reads every run's ``state.json`` of ``results`` (a folder written by :func:`run`) and says
    how far the study is: a table of done / training / not started per env and model, and the
    time left at the finished runs' median wall time with ``parallel`` tasks at once. A run trained
    in a group (``--group``; its state's ``group`` names the runs trained with it) counts its
    group's wall time over the group's size, so that the time left holds for groups too."""
    validation.integer("parallel (tasks at once)", parallel, low=1)
    results = Path(results)
    cfg, keys = load_config(results)
    cells: dict[tuple[str, str], dict[str, list[int]]] = {}
    walls, frames_left, partial = [], 0, 0.0
    for env_id, model, r in keys:
        cell = cells.setdefault((env_id, model), {"done": [], "training": [], "not started": []})
        budget = cfg.for_env(env_id).total_frames
        try:
            state = read_json(run_dir(results, env_id, model, r) / "state.json")
        except (FileNotFoundError, json.JSONDecodeError):
            state = None
        if state is not None and state.get("status") == "done":
            cell["done"].append(r)
            walls.append(float(state.get("wall_s", 0.0)) / len(state.get("group") or [r]))
        elif state is not None:
            cell["training"].append(r)
            frames_left += max(budget - int(state.get("frames", 0)), 0)
            partial += 1 - min(int(state.get("frames", 0)) / budget, 1.0)
        else:
            cell["not started"].append(r)
            frames_left += budget
            partial += 1.0
    n = sum(len(c["done"]) for c in cells.values())
    lines = [f"{results}: {n} of {len(keys)} run(s) done", "", "| env | model | done | training | not started |",
             "|---|---|---|---|---|"]  # fmt: skip
    env_rank = {e: i for i, e in enumerate(cfg.envs)}
    model_rank = {m: i for i, m in enumerate(cfg.models)}
    order = sorted(cells, key=lambda k: (env_rank.get(k[0], len(env_rank)), k[0], model_rank.get(k[1], len(model_rank)), k[1]))
    for env_id, model in order:
        c = cells[env_id, model]
        lines.append(
            f"| {env_id} | {model} | {counted_runs(c['done'])} | {counted_runs(c['training'])} | {counted_runs(c['not started'])} |"
        )
    lines.append("")
    if walls:
        median = sorted(walls)[len(walls) // 2]
        left = partial * median / parallel
        lines.append(
            f"Finished runs took {min(walls) / 60:.1f}-{max(walls) / 60:.1f} min each (median {median / 60:.1f}; "
            f"a run trained in a group of R, its group's wall time / R); {frames_left:,} frames left, "
            f"about {left / 3600:.1f} h at {parallel} task(s) at once (a task: one run, or one group)."
        )
    else:
        lines.append(f"No run finished yet; {frames_left:,} frames left.")
    return FolderStatus(cells, walls, frames_left, "\n".join(lines) + "\n")


RUN_FILES = ("state.json", "metrics.csv", "test_scores.csv")
"""The small files of a finished run that a report reads (beside ``probes/*.npz``); checkpoints,
TensorBoard logs, the progress file and the lock stay behind."""


@dataclass
class Exported:
    """What :func:`export_finished` copied: the finished runs, the runs left behind (not done) and
    every file written."""

    runs: list[tuple[str, str, int]]
    left: list[tuple[str, str, int]]
    files: list[Path]


def export_finished(results: str | Path, dest: str | Path) -> Exported:
    """Copies what a report of ``results`` needs, and nothing a commit should not hold, into
    ``dest``: ``config.json``, the cached random-policy scores, and for every finished run its
    ``state.json``, ``metrics.csv``, ``test_scores.csv`` and probes. ``saac.bench report`` on
    ``dest`` writes the same tables as on ``results`` restricted to the finished runs, and
    ``saac.bench run`` on a copy of ``dest`` resumes the study (the unfinished runs start again).

    Runs already in ``dest`` that ``results`` no longer has stay; a ``dest`` holding another
    config's runs is refused (:class:`ConfigMismatch`), as is ``dest`` inside ``results``."""
    results, dest = Path(results), Path(dest)
    saved = _saved_config(results)
    keys = [(str(e), str(m), int(r)) for e, m, r in saved.get("runs", [])]
    if dest.resolve() == results.resolve() or results.resolve() in dest.resolve().parents:
        raise ValueError(f"dest ({str(dest)!r}) must be outside the results folder {str(results)!r}")
    if (dest / "config.json").exists():
        theirs = read_config(dest)
        models = _folder_models(saved) | _folder_models(theirs)
        diff = _differing(_identity_of(saved.get("identity", {}), models), _identity_of(theirs.get("identity", {}), models))
        if diff:
            raise ConfigMismatch(
                f"dest {str(dest)!r} holds runs of another config (differs in {', '.join(diff)}); export to another folder"
            )
        # keep the runs listed there that this folder does not list
        saved = {**saved, "runs": sorted({tuple(k) for k in saved.get("runs", []) + theirs.get("runs", [])})}
    files: list[Path] = []

    def put(src: Path, to: Path) -> None:
        write_atomic(to, src.read_bytes())
        files.append(to)

    write_json(dest / "config.json", saved)
    files.append(dest / "config.json")
    if (results / RANDOM_SCORES).exists():
        put(results / RANDOM_SCORES, dest / RANDOM_SCORES)
    done, left = [], []
    for env_id, model, r in keys:
        src = run_dir(results, env_id, model, r)
        if _status(src) != "done":
            left.append((env_id, model, r))
            continue
        to = run_dir(dest, env_id, model, r)
        for name in RUN_FILES:
            if (src / name).exists():
                put(src / name, to / name)
        for p in sorted((src / "probes").glob("*.npz")):
            put(p, to / "probes" / p.name)
        done.append((env_id, model, r))
    return Exported(done, left, files)


class _Progress:
    """A tqdm bar over all runs' frames, fed from their progress files."""

    def __init__(self, dirs: list[tuple[str, Path]], total: int, enabled: bool) -> None:
        self.dirs, self.bar = dirs, None
        if enabled:
            from tqdm.auto import tqdm

            self.bar = tqdm(total=total, unit="frame", unit_scale=True, desc="protocol", mininterval=1.0, dynamic_ncols=True)

    def update(self) -> None:
        if self.bar is None:
            return
        frames = 0
        val: dict[str, list[float]] = {}
        for model, d in self.dirs:
            try:
                p = read_json(d / "progress.json")
            except (FileNotFoundError, json.JSONDecodeError):
                continue
            frames += int(p.get("frames", 0))
            if p.get("val") is not None:
                val.setdefault(model, []).append(float(p["val"]))
        self.bar.n = frames
        self.bar.set_postfix_str(" ".join(f"{m} {sum(v) / len(v):.3g}" for m, v in val.items()), refresh=False)
        self.bar.refresh()

    def close(self) -> None:
        if self.bar is not None:
            self.update()
            self.bar.close()


def run(cfg: ProtocolConfig, results: str | Path, options: RunOptions | None = None) -> list[dict[str, Any]]:
    """Trains, validates and tests every (env, model, run) of ``cfg`` into ``results``; runs
    already done are skipped, interrupted ones resume from their last checkpoint. Returns one
    summary per run; raises ``RuntimeError`` after the others finish if a run failed, and
    :class:`FolderBusy` at once if another ``run`` is working on ``results``. The embedded local
    Ray (no ``address``) listens on 127.0.0.1 only."""
    opts = options or RunOptions()
    validation.choice("executor", opts.executor, EXECUTORS)
    validation.choice("vec_env", opts.vec_env, VEC_ENVS)
    validation.number("cpus_per_run", opts.cpus_per_run, low=0.0, low_open=True)
    validation.number("gpus_per_run", opts.gpus_per_run, low=0.0)
    validation.integer("group (runs trained together)", opts.group, low=1)
    validate(cfg)
    results = Path(results)
    with driver_lock(results):
        return _drive(cfg, results, opts)


DRIVER_LOCK = ".driver.lock"
"""The file in a results folder that the ``run`` working on it holds locked (``flock``) and
writes its pid into."""


class FolderBusy(RuntimeError):
    """Another ``run`` (another process) is working on the results folder."""


@contextlib.contextmanager
def driver_lock(results: Path) -> Iterator[None]:
    """Holds ``<results>/.driver.lock`` for one ``run`` call: a second call on the folder while
    this one runs raises :class:`FolderBusy`, naming the folder and this process's pid. The lock is
    an ``flock``: the OS drops it when the process ends, however it ends, so a killed run leaves
    no stale lock behind."""
    import fcntl

    results.mkdir(parents=True, exist_ok=True)
    fd = os.open(results / DRIVER_LOCK, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            pid = os.pread(fd, 32, 0).decode(errors="replace").strip() or "not written yet"
            raise FolderBusy(
                f"results folder {str(results)!r} is in use by another saac.bench run (pid {pid}); wait for it to end "
                "(a later call resumes and adds runs), or give another results folder"
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield
    finally:
        os.close(fd)  # releases the lock


def _drive(cfg: ProtocolConfig, results: Path, opts: RunOptions) -> list[dict[str, Any]]:
    """:func:`run`'s work, under the folder's driver lock."""
    claim_results(cfg, results)

    # Run-major order: every (env, model) gets its run r before any gets run r + 1, so a study
    # stopped part way leaves the same number of finished runs per cell (give or take one).
    todo, summaries = [], []
    for r in range(cfg.runs):
        for env_id in cfg.envs:
            for model in cfg.models:
                d = run_dir(results, env_id, model, r)
                if _status(d) == "done":
                    summaries.append({"env": env_id, "model": model, "run": r, "status": "done", "skipped": True})
                else:
                    todo.append((env_id, model, r, d))
    if summaries:
        print(f"{len(summaries)} run(s) already done in {results}: skipped", flush=True)
    if not todo:
        return summaries
    cfg_dict = dataclasses.asdict(cfg)
    device = "cuda" if opts.gpus_per_run > 0 else "cpu"
    threads = max(1, int(opts.cpus_per_run))
    kwargs: dict[str, Any] = dict(vec_env=opts.vec_env, workers=opts.workers, threads=threads, device=device)
    progress = _Progress([(m, d) for _, m, _, d in todo], sum(cfg.for_env(e).total_frames for e, *_ in todo), opts.progress)
    if opts.group > 1 and device != "cpu":
        print(f"--group {opts.group}: a group trains on the CPU (saac.group); the runs on the GPU go one per task", flush=True)
    tasks = _tasks(todo, opts.group if device == "cpu" else 1)
    failures: list[str] = []
    try:
        if opts.executor == "inline":
            for task in tasks:
                try:
                    summaries += _execute(cfg_dict, task, kwargs)
                except Exception as e:  # noqa: BLE001 - any failure of a task, as on Ray: the others go on; its runs resume next call
                    failures += [f"{env_id} {model} run {r}: {type(e).__name__}: {e}" for env_id, model, r, _ in task]
                progress.update()
        else:
            summaries += _run_on_ray(cfg_dict, tasks, kwargs, opts, progress, failures)
    finally:
        progress.close()
    for s in summaries:
        if s.get("status") == "busy":
            print(f"{s['env']} {s['model']} run {s['run']}: skipped, another call is working on it", flush=True)
    if failures:
        raise RuntimeError("runs failed:\n" + "\n".join(failures))
    return summaries


_Task = list[tuple[str, str, int, Path]]
"""The runs one task works on, (env, model, run, folder) each: one run, or a group of one (env, model)."""


def _tasks(todo: _Task, group: int) -> list[_Task]:
    """``todo`` (in run-major order) as tasks: with ``group`` > 1 each (env, model)'s runs in
    groups of up to ``group`` runs, in run order, where the model can train in a group (the others,
    named once, one run per task); with ``group`` 1 one run per task."""
    if group == 1:
        return [[t] for t in todo]
    cells: dict[tuple[str, str], _Task] = {}
    for t in todo:
        cells.setdefault((t[0], t[1]), []).append(t)
    chunks: list[_Task] = []
    for (_, model), runs in cells.items():
        if groupable(model):
            chunks += [runs[i : i + group] for i in range(0, len(runs), group)]
        else:
            chunks += [[t] for t in runs]
    alone = sorted({m for _, m in cells if not groupable(m)})
    if alone:
        print(f"{', '.join(alone)}: cannot train in a group (saac.group groups the DQN, QR-DQN and A3C-LSTM families' runs); "
              "one run per task", flush=True)  # fmt: skip
    # run-major still: the groups holding every cell's first runs come first
    return sorted(chunks, key=lambda task: task[0][2])


def _execute(cfg_dict: dict[str, Any], task: _Task, kwargs: dict[str, Any]) -> list[dict[str, Any]]:
    """The summaries of one task's runs, trained in this process."""
    if len(task) == 1:
        env_id, model, r, d = task[0]
        return [execute_run(cfg_dict, env_id, model, r, str(d), **kwargs)]
    env_id, model = task[0][0], task[0][1]
    return execute_group(cfg_dict, env_id, model, [t[2] for t in task], [str(t[3]) for t in task], **kwargs)


RAY_PROBE_TIMEOUT_S = 5.0
"""How long ``--address`` waits for the head's port to answer before giving up."""
RAY_HEAD_PORT = 6379
"""The Ray head's GCS port unless ``ray start --head --port`` gives another."""


class RayUnreachable(ConnectionError, RuntimeError):
    """No Ray head answers at the ``--address`` given (the CLI prints it after ``error:``)."""


def _head_endpoint(address: str) -> tuple[str, int]:
    """``(host, port)`` of a ``host:port``, ``[v6]:port`` or ``ray://host:port`` address."""
    rest = address.split("://", 1)[1] if "://" in address else address
    host, sep, port = rest.rstrip("/").rpartition(":")
    if not sep or not host or not port.isdigit():
        raise ValueError(
            f"address must be host:port (the head's GCS port, {RAY_HEAD_PORT} unless `ray start --head --port` says), got {address!r}"
        )
    return host.strip("[]"), int(port)


def _join_ray(address: str, init: dict[str, Any]) -> None:
    """``ray.init(address=...)``, failing within seconds where no head answers (Ray itself
    retries a dead address for minutes). ``"auto"`` is left to Ray, which fails at once when it
    finds no cluster on this machine."""
    import socket

    import ray

    port = _head_endpoint(address)[1] if address != "auto" else RAY_HEAD_PORT
    hint = (
        f"start the head on that machine with `ray start --head --port {port} --num-cpus <n>` (and `ray start "
        f"--address <head ip>:{port}` on each other node), check that the port is reachable from here, "
        "or leave --address out to run on a local Ray"
    )
    if address != "auto":
        try:
            socket.create_connection(_head_endpoint(address), timeout=RAY_PROBE_TIMEOUT_S).close()
        except OSError as e:
            raise RayUnreachable(f"no Ray head answers at {address!r} ({e.strerror or type(e).__name__}); {hint}") from None
    try:
        ray.init(address=address, **init)
    except ConnectionError as e:
        raise RayUnreachable(f"could not join the Ray cluster at {address!r} ({e}); {hint}") from None


LOOPBACK = "127.0.0.1"
"""The address every server of the embedded local Ray listens on."""
_RAY_CLUSTER_ENV = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"
"""Ray's switch (read when ``ray`` is imported, and by the processes it starts) that, at ``0``,
keeps a node on the loopback address; otherwise Ray swaps 127.0.0.1 for the machine's own address."""


@contextlib.contextmanager
def _loopback_ray() -> Iterator[None]:
    """While in it, a Ray started here keeps to 127.0.0.1: the switch is set in the environment
    (the Ray processes started inherit it) and in ``ray``'s constants if already imported; both
    are restored on leaving, so that a later ``--address`` join is as before."""
    import ray._private.ray_constants as constants

    before_env, before = os.environ.get(_RAY_CLUSTER_ENV), getattr(constants, "ENABLE_RAY_CLUSTER", None)
    os.environ[_RAY_CLUSTER_ENV] = "0"
    if before is not None:
        constants.ENABLE_RAY_CLUSTER = False
    try:
        yield
    finally:
        if before_env is None:
            os.environ.pop(_RAY_CLUSTER_ENV, None)
        else:
            os.environ[_RAY_CLUSTER_ENV] = before_env
        if before is not None:
            constants.ENABLE_RAY_CLUSTER = before


def _run_on_ray(
    cfg_dict: dict[str, Any],
    tasks: list[_Task],
    kwargs: dict[str, Any],
    opts: RunOptions,
    progress: _Progress,
    failures: list[str],
) -> list[dict[str, Any]]:
    import ray

    with contextlib.ExitStack() as stack:
        started = False
        if not ray.is_initialized():
            init: dict[str, Any] = dict(
                include_dashboard=False, log_to_driver=False, configure_logging=True, logging_level="warning"
            )
            if opts.address:
                _join_ray(opts.address, init)
            else:  # an embedded local Ray: every server of it on the loopback address, none reachable from outside
                stack.enter_context(_loopback_ray())
                ray.init(num_cpus=opts.num_cpus, _node_ip_address=LOOPBACK, **init)
            started = True
        return _ray_tasks(cfg_dict, tasks, kwargs, opts, progress, failures, started)


def _ray_tasks(
    cfg_dict: dict[str, Any], tasks: list[_Task], kwargs: dict[str, Any], opts: RunOptions, progress: _Progress, failures: list[str],
    started: bool,
) -> list[dict[str, Any]]:  # fmt: skip
    """Every task of ``tasks`` (one run, or a group of runs trained together) as a Ray task on the
    Ray this process is connected to, shut down at the end when this call ``started`` it."""
    import ray

    refs: dict[Any, _Task] = {}
    try:
        resources = dict(num_cpus=opts.cpus_per_run, num_gpus=opts.gpus_per_run, max_retries=0)
        one, together = ray.remote(execute_run).options(**resources), ray.remote(execute_group).options(**resources)
        for task in tasks:
            if len(task) == 1:
                e, m, r, d = task[0]
                refs[one.remote(cfg_dict, e, m, r, str(d), **kwargs)] = task
            else:
                e, m = task[0][0], task[0][1]
                refs[together.remote(cfg_dict, e, m, [t[2] for t in task], [str(t[3]) for t in task], **kwargs)] = task
        pending, out = list(refs), []
        while pending:
            ready, pending = ray.wait(pending, num_returns=1, timeout=1.0)
            for ref in ready:
                try:
                    got = ray.get(ref)
                    out += got if isinstance(got, list) else [got]
                except Exception as e:  # noqa: BLE001 - any failure of a task (an error, a dead worker): the others go on; its runs resume next call
                    failures += [f"{e_id} {m} run {r}: {type(e).__name__}: {e}" for e_id, m, r, _ in refs[ref]]
            progress.update()
        return out
    except KeyboardInterrupt:
        for ref in refs:
            ray.cancel(ref, force=True)
        raise
    finally:
        if started:
            ray.shutdown()


__all__ = [
    "CONFIG_ADVICE",
    "ConfigMismatch",
    "DRIVER_LOCK",
    "FolderBusy",
    "FolderStatus",
    "RayUnreachable",
    "RunOptions",
    "claim_results",
    "driver_lock",
    "folder_status",
    "load_config",
    "read_config",
    "recorded_codes",
    "run",
]
