"""What every training group shares: each run's own generators, the grouped copy of a network,
the copies between the group and the runs' models, the grouped optimizer and the learn loop's
bookkeeping (callbacks, a run that stops early).

A group trains ``R`` runs of one algorithm and one set of settings as one batched network
(``saac.nn.grouped``): each run keeps its own SB3 model object (its env, replay or rollout
buffer, logger, counters, callbacks), and only the network's forward and backward passes and
the optimizer's step run on the runs stacked. Each run's randomness is its own
(:class:`RunRandomness`): what the model would draw from python's, numpy's and torch's global
generators when training alone, it draws from its own, so that run ``r`` of a group acts and
updates as the same run alone does, to float rounding (a batched GEMM may sum in another order
than an unbatched one).
"""

from __future__ import annotations

import copy
import random
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any, ClassVar

import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, ConvertCallback
from torch import nn

from saac.nn import HierarchicalPriorActivation, NoisyLinear, StochasticActivation
from saac.nn.grouped import (
    GroupedConv2d,
    GroupedHierarchicalPriorActivation,
    GroupedLinear,
    GroupedLSTMCell,
    GroupedNoisyLinear,
    GroupedStochasticActivation,
)
from saac.nn.units import CReLU
from saac.optim import GroupedAdam, GroupedRMSprop

ELEMENTWISE = (nn.ReLU, nn.LeakyReLU, nn.Tanh, nn.Sigmoid, nn.ELU, nn.GELU, nn.SiLU, nn.Identity, CReLU)
"""Modules without parameters that act on each element (or on the last axis): the same module
serves the grouped network, the run axis in front."""


class RunRandomness:
    """One run's python, numpy and torch (CPU) generators while it trains in a group.

    :meth:`capture` takes the global generators' states now (call it right after preparing the
    run's model: building one seeds them from its seed, a loaded training state sets them);
    inside :meth:`active` they are the global generators (the run's own code draws from them as
    it would alone), and afterwards the globals are as before. Between blocks ``numpy`` (a
    ``np.random.RandomState``) and ``torch`` (a ``torch.Generator``) hold the run's states, and
    the group draws from them directly: the same streams as the global generators in that state
    give (a ``RandomState`` is what numpy's global functions draw from).
    """

    def __init__(self, python: Any, numpy: Any, torch_state: torch.Tensor) -> None:
        self.python = python
        self.numpy = np.random.RandomState()
        self.numpy.set_state(numpy)
        self.torch = torch.Generator()
        self.torch.set_state(torch_state)

    @classmethod
    def capture(cls) -> RunRandomness:
        """The global generators' states now."""
        return cls(random.getstate(), np.random.get_state(), torch.get_rng_state())

    @contextmanager
    def active(self) -> Iterator[None]:
        """This run's generators as the global ones inside the block."""
        outer_py, outer_np, outer_t = random.getstate(), np.random.get_state(), torch.get_rng_state()
        random.setstate(self.python)
        np.random.set_state(self.numpy.get_state())
        torch.set_rng_state(self.torch.get_state())
        try:
            yield
        finally:
            self.python = random.getstate()
            self.numpy.set_state(np.random.get_state())
            self.torch.set_state(torch.get_rng_state())
            random.setstate(outer_py)
            np.random.set_state(outer_np)
            torch.set_rng_state(outer_t)

    @contextmanager
    def torch_active(self) -> Iterator[None]:
        """This run's torch generator as torch's default one inside the block (python's and
        numpy's untouched: cheaper than :meth:`active` where the run's code draws from torch
        only, as a rollout step's noise does); afterwards the default one is as before."""
        outer = torch.get_rng_state()
        torch.set_rng_state(self.torch.get_state())
        try:
            yield
        finally:
            self.torch.set_state(torch.get_rng_state())
            torch.set_rng_state(outer)

    @contextmanager
    def numpy_randint(self) -> Iterator[None]:
        """``np.random.randint`` draws from this run's numpy generator inside the block (SB3's
        replay buffers draw their indices with it), without the cost of swapping numpy's
        global state; nothing else changes."""
        outer = np.random.randint
        np.random.randint = self.numpy.randint
        try:
            yield
        finally:
            np.random.randint = outer


def _flatten_for_runs(m: nn.Flatten) -> nn.Flatten:
    start = m.start_dim + 1 if m.start_dim >= 0 else m.start_dim
    end = m.end_dim + 1 if m.end_dim >= 0 else m.end_dim
    return nn.Flatten(start, end)


def group_modules(modules: Sequence[nn.Module], generators: Sequence[torch.Generator]) -> nn.Module:
    """``R`` modules of one architecture as one grouped module, the run axis in front of every
    input and output: the layers of ``saac.nn.grouped`` for ``nn.Linear``, ``nn.Conv2d``,
    ``nn.LSTMCell``, the SA layer, NoisyNet's layer and HPA3C's layer (noise from
    ``generators[r]``); ``nn.Flatten`` shifted by the run axis; element-wise modules as they are;
    any other module a shallow copy of ``modules[0]`` whose children (and own parameters and
    buffers, stacked) are grouped in turn, so that its ``forward`` runs on the grouped children
    and its ``state_dict`` has the ungrouped module's names. A module with no grouped version
    (dropout units, batch norm) raises ValueError naming it."""
    m0 = modules[0]
    kind = type(m0)
    if any(type(m) is not kind for m in modules):
        raise ValueError(f"modules must be of one type, got {sorted({type(m).__name__ for m in modules})}")
    if isinstance(m0, NoisyLinear):
        return GroupedNoisyLinear(modules, generators)  # type: ignore[arg-type]
    if isinstance(m0, StochasticActivation):
        return GroupedStochasticActivation(modules, generators)  # type: ignore[arg-type]
    if isinstance(m0, HierarchicalPriorActivation):
        return GroupedHierarchicalPriorActivation(modules, generators)  # type: ignore[arg-type]
    if kind is nn.Linear:
        return GroupedLinear(modules)  # type: ignore[arg-type]
    if kind is nn.Conv2d:
        return GroupedConv2d(modules)  # type: ignore[arg-type]
    if kind is nn.LSTMCell:
        return GroupedLSTMCell(modules)  # type: ignore[arg-type]
    if kind is nn.Flatten:
        return _flatten_for_runs(m0)  # type: ignore[arg-type]
    if isinstance(m0, ELEMENTWISE):
        return copy.deepcopy(m0)
    if kind is not nn.Sequential and kind.forward is not nn.Module.forward and not list(m0.children()):
        raise ValueError(
            f"{kind.__name__} has no grouped version: a group trains networks of "
            f"{', '.join(sorted({'Linear', 'Conv2d', 'LSTMCell', 'Flatten', 'StochasticActivation', 'NoisyLinear', 'HierarchicalPriorActivation'}))} "
            f"and element-wise layers; train this model alone (group 1)"
        )
    g = copy.copy(m0)
    g._parameters, g._buffers, g._modules = {}, {}, {}
    g._non_persistent_buffers_set = set(m0._non_persistent_buffers_set)
    for name, p in m0._parameters.items():
        if p is None:
            g._parameters[name] = None
            continue
        stacked = torch.stack([m._parameters[name].detach() for m in modules]).clone()  # type: ignore[union-attr]
        g._parameters[name] = nn.Parameter(stacked, requires_grad=p.requires_grad)
    for name, b in m0._buffers.items():
        g._buffers[name] = None if b is None else torch.stack([m._buffers[name] for m in modules]).clone()  # type: ignore[misc]
    for name, child in m0._modules.items():
        if child is None:
            g._modules[name] = None
            continue
        g._modules[name] = group_modules([m._modules[name] for m in modules], generators)  # type: ignore[misc]
    return g


class TensorMap:
    """The tensors of a grouped module (``(R, ...)``, under the ungrouped names) beside run ``r``'s
    tensors in ``modules[r]``: :meth:`to_runs` copies the group's into the runs' (one foreach
    copy), :meth:`from_runs` the other way."""

    def __init__(self, grouped: nn.Module, modules: Sequence[nn.Module]) -> None:
        gstate = grouped.state_dict(keep_vars=True)
        states = [m.state_dict(keep_vars=True) for m in modules]
        names = list(states[0])
        if set(gstate) != set(names):
            raise ValueError(
                f"the grouped module's tensors {sorted(set(gstate) ^ set(names))} do not match the runs' (a layer without its grouped twin?)"
            )
        self.names = names
        self.grouped = [gstate[n].data for n in names]
        self.runs = [[s[n].data for n in names] for s in states]

    def to_runs(self, runs: Sequence[int] | None = None) -> None:
        which = range(len(self.runs)) if runs is None else runs
        dst = [t for r in which for t in self.runs[r]]
        src = [g[r] for r in which for g in self.grouped]
        if dst:
            torch._foreach_copy_(dst, src)

    def from_runs(self) -> None:
        for r, run in enumerate(self.runs):
            torch._foreach_copy_([g[r] for g in self.grouped], run)


def named_by_identity(module: nn.Module) -> dict[int, str]:
    """``id(parameter) -> name`` over ``module``'s parameters."""
    return {id(p): n for n, p in module.named_parameters()}


OPTIMIZERS = {torch.optim.Adam: GroupedAdam, torch.optim.RMSprop: GroupedRMSprop}
"""The optimizers a group can step, and the grouped optimizer that steps each (``saac.optim``'s
fused ``RMSprop`` is a ``torch.optim.RMSprop``)."""


class OptimizerMap:
    """The grouped optimizer over a grouped module's parameters, in the order of the runs' own
    optimizers (``optimizers[r]`` over ``owners[r]``'s parameters), with their hyperparameters,
    each run's gradients clipped to ``max_grad_norm`` alone; :meth:`to_runs` writes each run's
    state into its own optimizer (what its checkpoint saves), :meth:`from_runs` stacks the runs'
    states into the group's (a resumed run's)."""

    def __init__(
        self,
        grouped_owner: nn.Module,
        owners: Sequence[nn.Module],
        optimizers: Sequence[torch.optim.Optimizer],
        max_grad_norm: float | None,
    ) -> None:
        opt0 = optimizers[0]
        base = next((b for b in OPTIMIZERS if isinstance(opt0, b)), None)
        if base is None or any(type(o) is not type(opt0) for o in optimizers):
            raise ValueError(
                f"a group steps {', '.join(c.__name__ for c in OPTIMIZERS)} (one class for every run), got "
                f"{sorted({type(o).__name__ for o in optimizers})}; train this model alone (group 1)"
            )
        if any(len(o.param_groups) != 1 for o in optimizers):
            raise ValueError("a group steps optimizers of one parameter group; train this model alone (group 1)")
        gparams = dict(grouped_owner.named_parameters())
        self.names = [named_by_identity(owners[0])[id(p)] for p in opt0.param_groups[0]["params"]]
        for r, (owner, opt) in enumerate(zip(owners, optimizers)):
            ids = named_by_identity(owner)
            if [ids.get(id(p)) for p in opt.param_groups[0]["params"]] != self.names:
                raise ValueError(f"run {r}'s optimizer holds other parameters than run 0's")
        hyper = {k: v for k, v in opt0.param_groups[0].items() if k not in ("params",)}
        for r, opt in enumerate(optimizers[1:], 1):
            other = {k: v for k, v in opt.param_groups[0].items() if k != "params"}
            if other != hyper:
                raise ValueError(f"run {r}'s optimizer settings {other} differ from run 0's {hyper}")
        kwargs = {k: v for k, v in hyper.items() if k in opt0.defaults and k not in ("initial_lr",)}
        if base is torch.optim.Adam and kwargs.get("foreach") is None:
            # torch's multi-tensor Adam: on the CPU the single-tensor step's values bit for bit, in a
            # few calls instead of a Python loop over the parameters (saac.policies.recurrent.ADAM_DEFAULTS)
            kwargs["foreach"] = True
        self.grouped_params = [gparams[n] for n in self.names]
        self.optimizer = OPTIMIZERS[base](self.grouped_params, runs=len(owners), max_grad_norm=max_grad_norm, **kwargs)
        self.optimizers = list(optimizers)
        self._params = [[dict(owner.named_parameters())[n] for n in self.names] for owner in owners]

    def set_lr(self, lr: float) -> None:
        for g in self.optimizer.param_groups:
            g["lr"] = lr

    @torch.no_grad()
    def to_runs(self, runs: Sequence[int] | None = None) -> None:
        """Each run's (or the runs ``runs``') slice of the group's optimizer state into its own
        optimizer: run ``r``'s state as it would hold alone (the step count is the group's)."""
        dst: list[torch.Tensor] = []
        src: list[torch.Tensor] = []
        for r in range(len(self.optimizers)) if runs is None else runs:
            opt = self.optimizers[r]
            for gp, p in zip(self.grouped_params, self._params[r]):
                gstate = self.optimizer.state.get(gp)
                if not gstate:
                    continue
                have = opt.state.get(p)
                if not have or set(have) != set(gstate):
                    have = opt.state[p] = {
                        k: (v[r].clone() if v.dim() and v.shape[0] == len(self.optimizers) else v.clone())
                        if isinstance(v, torch.Tensor) else v
                        for k, v in gstate.items()
                    }  # fmt: skip
                    continue
                for k, v in gstate.items():
                    if isinstance(v, torch.Tensor):
                        dst.append(have[k])
                        src.append(v[r] if v.dim() and v.shape[0] == len(self.optimizers) else v)
                    else:
                        have[k] = v
        if dst:
            torch._foreach_copy_(dst, src)

    @torch.no_grad()
    def from_runs(self) -> None:
        """The runs' optimizer states stacked into the group's (nothing where no run has stepped)."""
        states = [[opt.state.get(p) for p in params] for opt, params in zip(self.optimizers, self._params)]
        if not any(s for run in states for s in run):
            return
        for i, gp in enumerate(self.grouped_params):
            per_run = [run[i] for run in states]
            if not any(per_run):  # a parameter no run has stepped (frozen: no gradient): no state, as alone
                continue
            if not all(per_run):
                raise ValueError("the runs' optimizers have stepped different parameters: train them alone (group 1)")
            merged: dict[str, Any] = {}
            for k, v0 in per_run[0].items():  # type: ignore[union-attr]
                if isinstance(v0, torch.Tensor) and v0.dim() == 0:  # the step count: one for the group
                    steps = {float(s[k]) for s in per_run}  # type: ignore[index]
                    if len(steps) > 1:
                        raise ValueError(
                            f"the runs' optimizers are at different steps {sorted(steps)}: a group steps them together"
                        )
                    merged[k] = v0.clone()
                elif isinstance(v0, torch.Tensor):
                    merged[k] = torch.stack([s[k] for s in per_run]).clone()  # type: ignore[index]
                else:
                    merged[k] = v0
            self.optimizer.state[gp] = merged


def check_same(models: Sequence[Any], names: Sequence[str]) -> None:
    """ValueError unless every model has the same value of each attribute in ``names``."""
    for name in names:
        values = [getattr(m, name, None) for m in models]
        for r, v in enumerate(values[1:], 1):
            if repr(v) != repr(values[0]):
                raise ValueError(
                    f"the runs of a group must share their settings: {name} is {v!r} in run {r} and {values[0]!r} in run 0"
                )


def reads_model(callback: BaseCallback, event: str) -> bool:
    """Whether ``callback``'s ``event`` (``"on_step"``, ``"on_rollout_start"``, ...) may read the
    model's parameters, so that a group must write them into the model first. A callback says
    so by a method ``reads_model(event) -> bool`` (the protocol's and the live probe's do); a
    ``CallbackList`` asks its callbacks; any other callback is taken to read the model at every
    event (correct, and slower: the group then writes every step)."""
    if isinstance(callback, CallbackList):
        return any(reads_model(c, event) for c in callback.callbacks)
    if isinstance(callback, ConvertCallback) and callback.callback is None:  # SB3's stand-in for no callback
        return False
    own = getattr(callback, "reads_model", None)
    if callable(own):
        return bool(own(event))
    return True


class RunCallbacks:
    """Each run's callback of one ``learn`` (SB3's ``_setup_learn`` made it), called with the
    run's model written and its generators active where the callback reads the model
    (:func:`reads_model`: reading the parameters or drawing, e.g. a validation or a checkpoint)."""

    def __init__(
        self, callbacks: Sequence[BaseCallback], randomness: Sequence[RunRandomness], sync: Callable[[list[int]], None]
    ) -> None:
        self.callbacks, self.randomness, self.sync = list(callbacks), list(randomness), sync

    def call(self, r: int, event: str, **kwargs: Any) -> Any:
        if not reads_model(self.callbacks[r], event):  # it reads neither the parameters nor the generators
            return getattr(self.callbacks[r], event)(**kwargs)
        self.sync([r])
        with self.randomness[r].active():
            return getattr(self.callbacks[r], event)(**kwargs)


def on_cpu(model: Any) -> bool:
    """Whether ``model`` trains on the CPU (a group's runs must)."""
    return torch.device(getattr(model, "device", "cpu")).type == "cpu"


class TrainingGroup:
    """What the groups share (before an algorithm's group in the bases): ``R`` models of one
    algorithm and one set of settings, ``randomness[r]`` run ``r``'s generators
    (:class:`RunRandomness`, captured right after its model was built or loaded), and
    :meth:`learn`, ``model.learn`` for every model at once, as SB3's loop: each run's
    ``_setup_learn`` (under its generators), the callbacks' ``on_training_start``, iterations
    (:meth:`_iterate`, the algorithm's) until the budget is trained, ``on_training_end``. A run
    whose callback returns False leaves the group where SB3's loop stops (:meth:`_drop`) and the
    others go on. Afterwards every model holds its own parameters, optimizer state and counters.

    An algorithm's group gives :meth:`_check` (refusing models it cannot train), :meth:`_build`
    (its grouped network and optimizer from the models as they are), :meth:`_write` (the group's
    state into the models) and :meth:`_iterate`."""

    default_log_interval: ClassVar[int]
    default_tb_log_name: ClassVar[str]

    def __init__(self, models: Sequence[Any], randomness: Sequence[RunRandomness]) -> None:
        self.models = list(models)
        if not self.models or len(randomness) != len(self.models):
            raise ValueError(f"randomness must hold one RunRandomness per model ({len(self.models)}), got {len(randomness)}")
        for r, m in enumerate(self.models):
            if not on_cpu(m):
                raise ValueError(
                    f"model {r} is on {m.device}: a group trains on the CPU (its runs' generators are CPU "
                    "generators); train runs on a GPU alone (group 1)"
                )
        self._check(self.models)
        self.randomness = list(randomness)
        self._current = False
        self._total = 0
        self._iterations = 0
        self._build()

    @property
    def runs(self) -> int:
        """The number of runs the group trains now."""
        return len(self.models)

    def _check(self, models: list[Any]) -> None:
        raise NotImplementedError

    def _build(self) -> None:
        """The grouped network and optimizer from the models as they are; sets ``_current``."""
        raise NotImplementedError

    def _write(self, runs: Sequence[int] | None) -> None:
        raise NotImplementedError

    def _iterate(self, cbs: RunCallbacks, log_interval: int | None) -> RunCallbacks:
        """One iteration of every run (a collection phase or rollout and its update); returns the
        callbacks of the runs that go on (after :meth:`_drop` where some stopped)."""
        raise NotImplementedError

    def sync(self, runs: Sequence[int] | None = None) -> None:
        """Every run's (or the runs ``runs``') parameters, noise and optimizer state written into
        its model (nothing to write after a ``learn`` that some runs left early: each model
        holds its own)."""
        if self._current:
            self._write(runs)

    def _drop(self, stopped: set[int], cbs: RunCallbacks) -> RunCallbacks:
        """The group without the runs ``stopped`` (their callbacks returned False: their models
        are written and hold their state); the callbacks of the others."""
        self.sync()
        keep = [r for r in range(self.runs) if r not in stopped]
        self.models = [self.models[r] for r in keep]
        self.randomness = [self.randomness[r] for r in keep]
        if self.models:
            self._build()
        return RunCallbacks([cbs.callbacks[r] for r in keep], self.randomness, self.sync)

    def learn(
        self,
        total_timesteps: int,
        callbacks: Sequence[BaseCallback | None] | None = None,
        log_interval: int | None = None,
        tb_log_name: str | None = None,
        reset_num_timesteps: bool = True,
    ) -> Any:
        """``model.learn(total_timesteps, callbacks[r], log_interval, tb_log_name,
        reset_num_timesteps)`` for every run ``r`` at once (the algorithm's own defaults where
        None); the runs must be at one point of training."""
        cbs_in = list(callbacks) if callbacks is not None else [None] * self.runs
        if len(cbs_in) != self.runs:
            raise ValueError(f"callbacks must hold one callback (or None) per run ({self.runs}), got {len(cbs_in)}")
        log_interval = self.default_log_interval if log_interval is None else log_interval
        name = self.default_tb_log_name if tb_log_name is None else tb_log_name
        made, totals = [], set()
        for r, m in enumerate(self.models):
            with self.randomness[r].active():
                total, cb = m._setup_learn(total_timesteps, cbs_in[r], reset_num_timesteps, name, False)
            made.append(cb)
            totals.add(total)
        if len(totals) > 1 or len({m.num_timesteps for m in self.models}) > 1:
            raise ValueError(
                f"the runs of a group must be at one point of training: num_timesteps {[m.num_timesteps for m in self.models]}"
            )
        everyone = (list(self.models), list(self.randomness), made)
        self._total, self._iterations = totals.pop(), 0
        self._build()  # from the models as _setup_learn left them (a resumed run's parameters and optimizer state)
        cbs = RunCallbacks(made, self.randomness, self.sync)
        for r in range(self.runs):
            cbs.call(r, "on_training_start", locals_={}, globals_={})
        try:
            while self.models and self.models[0].num_timesteps < self._total:
                cbs = self._iterate(cbs, log_interval)
        finally:
            self.sync()
            self.models, self.randomness = everyone[0], everyone[1]
        final = RunCallbacks(everyone[2], self.randomness, lambda runs: None)  # the models are written
        for r in range(self.runs):
            final.call(r, "on_training_end")
        if len({(m.num_timesteps, m._n_updates) for m in self.models}) == 1:
            self._build()
        else:  # runs left early: the models hold their state, and a next learn refuses runs at different points
            self._current = False
        return self


__all__ = [
    "ELEMENTWISE",
    "OPTIMIZERS",
    "OptimizerMap",
    "RunCallbacks",
    "RunRandomness",
    "TensorMap",
    "TrainingGroup",
    "check_same",
    "group_modules",
    "named_by_identity",
    "on_cpu",
    "reads_model",
]
