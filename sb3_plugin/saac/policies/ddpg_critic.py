"""The DDPG family's critic when it is not SB3's: the action joining at a chosen hidden layer
(Lillicrap et al.: the second), LayerNorm after every hidden layer (Plappert et al.'s reference
critic for parameter noise), small uniform final layers (Lillicrap et al.: U(+-3e-3))."""

from __future__ import annotations

import torch
from gymnasium import spaces
from stable_baselines3.common.policies import BaseModel
from stable_baselines3.common.preprocessing import get_action_dim
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from saac import validation
from saac.policies.layers import mlp, net_arch_list


def uniform_final_init(layer: nn.Linear, bound: float) -> None:
    """Weights and biases of ``layer`` from U(-bound, bound) (Lillicrap et al.'s final layers)."""
    with torch.no_grad():
        layer.weight.uniform_(-bound, bound)
        layer.bias.uniform_(-bound, bound)


class QNetwork(nn.Module):
    """``Q(s, a) = joint(cat[obs_net(phi(s)), a])``: the first ``action_layer`` hidden layers see
    the features only, the rest (and the output) see the action too; ``layer_norm`` puts a
    LayerNorm after every hidden layer, before its non-linearity (Plappert et al.)."""

    def __init__(self, features_dim: int, action_dim: int, net_arch: list[int], activation_fn: type[nn.Module],
                 action_layer: int, layer_norm: bool, final_layer_init: float | None) -> None:  # fmt: skip
        super().__init__()
        self.obs_net, width = mlp(features_dim, net_arch[:action_layer], activation_fn, layer_norm=layer_norm)
        joint, width = mlp(width + action_dim, net_arch[action_layer:], activation_fn, layer_norm=layer_norm)
        out = nn.Linear(width, 1)
        if final_layer_init is not None:
            uniform_final_init(out, final_layer_init)
        self.joint_net = nn.Sequential(*joint, out)

    def forward(self, features: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        return self.joint_net(torch.cat([self.obs_net(features), actions], dim=1))


class DDPGCritic(BaseModel):
    """SB3's ``ContinuousCritic`` interface (``forward`` gives every Q, ``q1_forward`` the first)
    over :class:`QNetwork` s.

    :param action_layer: the hidden layer the action joins at: 0 with the input (SB3's critic),
        1 after the first hidden layer (Lillicrap et al.), up to ``len(net_arch)`` (the output).
    :param layer_norm: LayerNorm after every hidden layer (Plappert et al.'s critic).
    :param final_layer_init: the output layer's weights and biases from U(-b, b); none for
        torch's default.
    Other arguments as SB3's ``ContinuousCritic``.
    """

    features_extractor: BaseFeaturesExtractor

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        net_arch: list[int],
        features_extractor: BaseFeaturesExtractor,
        features_dim: int,
        activation_fn: type[nn.Module] = nn.ReLU,
        normalize_images: bool = True,
        n_critics: int = 2,
        share_features_extractor: bool = True,
        action_layer: int = 0,
        layer_norm: bool = False,
        final_layer_init: float | None = None,
    ) -> None:
        super().__init__(
            observation_space, action_space, features_extractor=features_extractor, normalize_images=normalize_images
        )
        net_arch = net_arch_list("net_arch (the critic's hidden widths)", net_arch)
        validation.integer("critic_action_layer", action_layer, low=0, high=len(net_arch))
        self.share_features_extractor = share_features_extractor
        self.n_critics = n_critics
        self.q_networks: list[QNetwork] = []
        for idx in range(n_critics):
            q_net = QNetwork(features_dim, get_action_dim(action_space), net_arch, activation_fn, action_layer, layer_norm,
                             final_layer_init)  # fmt: skip
            self.add_module(f"qf{idx}", q_net)
            self.q_networks.append(q_net)

    def forward(self, obs: torch.Tensor, actions: torch.Tensor) -> tuple[torch.Tensor, ...]:
        # as SB3's: the features extractor learns from the actor's loss only when it is shared
        with torch.set_grad_enabled(not self.share_features_extractor):
            features = self.extract_features(obs, self.features_extractor)
        return tuple(q_net(features, actions) for q_net in self.q_networks)

    def q1_forward(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        with torch.no_grad():
            features = self.extract_features(obs, self.features_extractor)
        return self.q_networks[0](features, actions)


__all__ = ["DDPGCritic", "QNetwork", "uniform_final_init"]
