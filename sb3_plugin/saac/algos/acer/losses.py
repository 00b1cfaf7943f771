"""ACER's estimators (Wang et al. 2017, discrete actions), as plain functions on tensors.

Shapes: ``T`` steps x ``N`` envs, ``A`` actions. ``f`` is the current policy ``pi(.|x)``, ``mu``
the behaviour policy that chose the stored action, ``rho = f / mu``.

- Retrace (:func:`retrace_targets`): from ``Q_ret = V(x_T)`` backwards,
  ``Q_ret <- r_t + gamma Q_ret`` (0 after a terminal), store it, then
  ``Q_ret <- min(1, rho_t) (Q_ret - Q(x_t, a_t)) + V(x_t)``.
- Truncated importance sampling with bias correction (:func:`acer_policy_objective`):
  ``g = min(c, rho_t) grad log f(a_t) (Q_ret - V) + sum_a [1 - c / rho(a)]_+ f(a) grad log f(a) (Q(a) - V)``.
- Efficient trust region (:func:`trust_region_projection`): with ``k = grad_f KL(f_avg || f)``,
  ``z* = g - max(0, (k.g - delta) / |k|^2) k``, backpropagated from ``f`` into the network. The
  ``g`` projected is that of the whole policy objective, the entropy bonus included
  (``g = grad_f [objective + ent_coef H(f)]``), as in the reference implementations.
"""

from __future__ import annotations

from typing import NamedTuple

import torch

LOG_EPS = 1e-6
"""Added to probabilities inside logarithms and ratios (a probability can underflow to 0)."""


def retrace_targets(
    rewards: torch.Tensor,
    dones: torch.Tensor,
    q_taken: torch.Tensor,
    values: torch.Tensor,
    rho_taken: torch.Tensor,
    bootstrap: torch.Tensor,
    gamma: float,
) -> torch.Tensor:
    """The Retrace targets ``Q_ret`` ``(T, N)`` (Wang et al. 2017, eq. 5 with lambda = 1, truncation
    ``min(1, rho)``). ``dones[t] = 1`` when the episode ended after step ``t`` (it cuts the
    return); ``bootstrap`` is ``V(x_T)``. Inputs are treated as constants."""
    q_ret = bootstrap.detach()
    out = torch.empty_like(rewards)
    for t in reversed(range(rewards.shape[0])):
        q_ret = rewards[t] + gamma * (1.0 - dones[t]) * q_ret
        out[t] = q_ret
        q_ret = rho_taken[t].detach().clamp(max=1.0) * (q_ret - q_taken[t].detach()) + values[t].detach()
    return out


def truncated_importance_weights(rho: torch.Tensor, c: float) -> tuple[torch.Tensor, torch.Tensor]:
    """``(min(c, rho), [1 - c / rho]_+)``: the truncated weight of the sampled action and the
    bias-correction weight (0 where ``rho <= c``, so the two together are unbiased)."""
    return rho.clamp(max=c), (1.0 - c / (rho + LOG_EPS)).clamp(min=0.0)


def acer_policy_objective(
    f: torch.Tensor,
    actions: torch.Tensor,
    q: torch.Tensor,
    behaviour_probs: torch.Tensor,
    q_ret: torch.Tensor,
    c: float,
) -> torch.Tensor:
    """The per-sample objective whose gradient in ``f`` is ACER's ``g`` (shape of ``f`` without
    its action axis): ``min(c, rho_a) log f(a) (Q_ret - V) + sum_b [1 - c/rho_b]_+ f(b) log f(b) (Q(b) - V)``
    with every factor but the logarithms held constant (``f(b)`` outside the log is the
    expectation's weight), ``V = sum_b f(b) Q(b)``."""
    f_const, q_const = f.detach(), q.detach()
    v = (f_const * q_const).sum(-1)
    rho = f_const / (behaviour_probs + LOG_EPS)  # an untaken action's mu can underflow to 0 (0 / 0 = nan)
    rho_bar, correction = truncated_importance_weights(rho, c)
    a = actions.long().unsqueeze(-1)
    log_f = torch.log(f + LOG_EPS)
    truncated = rho_bar.gather(-1, a).squeeze(-1) * log_f.gather(-1, a).squeeze(-1) * (q_ret.detach() - v)
    bias = (correction * f_const * (q_const - v.unsqueeze(-1)) * log_f).sum(-1)
    return truncated + bias


def kl_gradient(f_average: torch.Tensor, f: torch.Tensor) -> torch.Tensor:
    """``k = d KL(f_avg || f) / d f = -f_avg / f`` (per sample, in the probabilities)."""
    return -f_average / (f.detach() + LOG_EPS)


def trust_region_projection(g: torch.Tensor, k: torch.Tensor, delta: float) -> torch.Tensor:
    """``z* = g - max(0, (k.g - delta) / |k|^2) k`` per sample (rows of the last axis): the
    closest step to ``g`` whose linearised KL ``k.z`` is at most ``delta`` (equal when active)."""
    excess = ((k * g).sum(-1, keepdim=True) - delta).clamp(min=0.0)
    return g - excess / (k * k).sum(-1, keepdim=True).clamp(min=1e-12) * k


class ACERLoss(NamedTuple):
    """The scalar loss to minimise and what is logged of it."""

    loss: torch.Tensor
    policy_loss: float
    """minus the mean per-sample policy objective (before the trust region)."""
    q_loss: float
    entropy: float
    rho: float
    """mean importance weight of the taken actions."""
    trust_region_active: float
    """fraction of samples whose step the trust region shortened."""


def acer_loss(
    logits: torch.Tensor,
    q: torch.Tensor,
    average_logits: torch.Tensor | None,
    actions: torch.Tensor,
    rewards: torch.Tensor,
    dones: torch.Tensor,
    behaviour_probs: torch.Tensor,
    gamma: float,
    c: float,
    delta: float,
    q_coef: float,
    ent_coef: float,
) -> ACERLoss:
    """ACER's loss on one segment: ``logits`` and ``q`` of ``T + 1`` steps (the last is the bootstrap
    observation), the average network's ``average_logits`` of the ``T`` steps (None: no trust
    region). ``-mean(z* . f) + q_coef 0.5 mean((Q_ret - Q(a))^2)`` with ``z*`` the projection of
    ``g = grad_f [objective + ent_coef H(f)]`` per sample: the policy gradient, entropy bonus
    included, is ``z*`` backpropagated through ``f`` (the reference implementations project the
    whole policy objective), and the Q head regresses on the Retrace target. Without the trust
    region ``z* = g``: the gradient of ``-objective - ent_coef H(f)``."""
    n_steps = actions.shape[0]
    f = torch.softmax(logits[:n_steps], -1)
    q_t = q[:n_steps]
    with torch.no_grad():
        values = (f * q_t).sum(-1)
        bootstrap = (torch.softmax(logits[n_steps], -1) * q[n_steps]).sum(-1)
        rho_taken = (f / (behaviour_probs + LOG_EPS)).gather(-1, actions.long().unsqueeze(-1)).squeeze(-1)
    q_taken = q_t.gather(-1, actions.long().unsqueeze(-1)).squeeze(-1)
    q_ret = retrace_targets(rewards, dones, q_taken, values, rho_taken, bootstrap, gamma)
    objective = acer_policy_objective(f, actions, q_t, behaviour_probs, q_ret, c)
    entropies = -(f * torch.log(f + LOG_EPS)).sum(-1)
    # per sample (each row of f has its own terms); the entropy bonus goes inside the trust region
    (g,) = torch.autograd.grad((objective + ent_coef * entropies).sum(), f, retain_graph=True)
    z = g
    active = torch.zeros(())
    if average_logits is not None:
        k = kl_gradient(torch.softmax(average_logits.detach(), -1), f)
        z = trust_region_projection(g, k, delta)
        active = (((k * g).sum(-1) - delta) > 0).float().mean()
    surrogate = -(z.detach() * f).sum(-1).mean()  # its gradient is -z* through f
    entropy = entropies.detach().mean()
    q_loss = 0.5 * (q_ret - q_taken).pow(2).mean()
    loss = surrogate + q_coef * q_loss
    if not torch.isfinite(loss):
        raise FloatingPointError(
            f"ACER's loss is not finite (policy {surrogate.item()}, Q {q_loss.item()}, entropy {entropy.item()}): the network "
            "diverged; lower learning_rate or max_grad_norm, or scale the rewards"
        )
    return ACERLoss(loss, -objective.mean().item(), q_loss.item(), entropy.item(), rho_taken.mean().item(), active.item())


__all__ = [
    "ACERLoss",
    "acer_loss",
    "acer_policy_objective",
    "kl_gradient",
    "retrace_targets",
    "trust_region_projection",
    "truncated_importance_weights",
]
