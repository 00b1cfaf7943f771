"""Every setting is checked the same way (saac.validation): the error names the parameter and
the values it allows, tried as a new user would."""

from __future__ import annotations

import re

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.env_util import make_vec_env

import saac
from saac import validation


def test_the_helpers_accept_what_they_say_and_name_the_rest():
    assert validation.integer("n", np.int64(3), low=1) == 3
    assert validation.boolean("flag", np.bool_(True)) is True
    assert validation.number("lr", 1, low=0.0, low_open=True) == 1.0
    assert validation.choice("mode", "b", ("a", "b")) == "b"
    assert validation.int_list("widths", (64, 32)) == [64, 32]
    cases = [
        (lambda: validation.integer("n_envs", True, low=1), "n_envs must be an int >= 1, got True"),
        (lambda: validation.integer("n_envs", 2.0, low=1), "n_envs must be an int >= 1, got 2.0"),
        (lambda: validation.integer("k", 9, low=1, high=4), "k must be an int in [1, 4], got 9"),
        (lambda: validation.boolean("max_pool", "yes"), "max_pool must be True or False, got 'yes'"),
        (lambda: validation.boolean("max_pool", 1), "max_pool must be True or False, got 1"),
        (lambda: validation.number("gamma", float("nan"), low=0.0, high=1.0), "gamma must be a finite number >= 0 and <= 1"),
        (lambda: validation.number("lr", 0.0, low=0.0, low_open=True), "lr must be a finite number > 0, got 0.0"),
        (lambda: validation.choice("color", ["rgb"], ("rgb", "gray")), "color must be one of ('rgb', 'gray'), got ['rgb']"),
        (lambda: validation.choice("color", "RGB", ("rgb", "gray")), "color must be one of ('rgb', 'gray'), got 'RGB'"),
        (lambda: validation.int_list("net_arch", [64, 0]), "net_arch must be a list of ints >= 1, got [64, 0]"),
        (lambda: validation.names("models", ["a", "a"], ("a", "b")), "models must not repeat a name"),
        (lambda: validation.names("models", "a", ("a", "b")), "models must be a non-empty list of names"),
    ]
    for call, message in cases:
        with pytest.raises(ValueError, match=re.escape(message)):
            call()


@pytest.mark.parametrize("keyword", ["max_pool", "full_action_space"])
def test_env_flags_refuse_strings(keyword):
    with pytest.raises(ValueError, match=f"{keyword} must be True or False, got 'yes'"):
        gym.make("saac/Pong-v0", **{keyword: "yes"})


def test_wrapper_flags_refuse_strings():
    with pytest.raises(ValueError, match="max_pool must be True or False"):
        saac.StochasticFrameSkip(gym.make("CartPole-v1"), max_pool="yes")


def test_recurrent_a2c_names_its_variants_for_a_missing_or_unknown_policy():
    env = make_vec_env("saac/CueRecall-v0", n_envs=1)
    for bad in (None, "SA4C", saac.StochasticActPolicy):
        with pytest.raises(ValueError, match=r"policy must be a variant name of RecurrentA2C or a policy class: one of \[") as e:
            saac.RecurrentA2C(bad, env)
        assert all(f"'{name}'" in str(e.value) for name in saac.RecurrentA2C.VARIANTS)


@pytest.mark.parametrize("algo", [saac.A2C, saac.PPO])
def test_feed_forward_algorithms_name_their_policies(algo):
    env = make_vec_env("CartPole-v1", n_envs=1)
    with pytest.raises(ValueError, match=r"policy must be a variant name of .* one of \['StochasticActPolicy'") as e:
        algo("StochasticPolicy", env)  # the closest name first
    assert "'NoisyNetPolicy'" in str(e.value) and f"'SA-{algo.__name__}'" in str(e.value)
    with pytest.raises(ValueError, match="policy must be a variant name"):
        algo(None, env)


def test_policy_flags_are_checked():
    env = make_vec_env("CartPole-v1", n_envs=1)
    with pytest.raises(ValueError, match="factorised must be True or False"):
        saac.A2C("NoisyNetPolicy", env, policy_kwargs={"factorised": "no"})
    with pytest.raises(ValueError, match="crelu must be True or False"):
        saac.RecurrentA2C("HPA3C", make_vec_env("saac/CueRecall-v0", n_envs=1), policy_kwargs={"crelu": "yes"})
    with pytest.raises(ValueError, match="net_arch"):
        saac.A2C("StochasticActPolicy", env, policy_kwargs={"net_arch": [64, "wide"]})


def test_the_protocol_accepts_a_module_prefixed_id_and_names_a_missing_module():
    from saac.bench.config import check_env

    check_env("saac:saac/CueRecall-v0", {}).close()
    with pytest.raises(ValueError, match="its module 'no_such_pkg' cannot be imported"):
        check_env("no_such_pkg:ns/Env-v0", {})
