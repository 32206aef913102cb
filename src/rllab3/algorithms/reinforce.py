"""REINFORCE, as the lab ran it, in one file (CleanRL's spirit: read it top to bottom).

The maths mirrors the report's equations:

    G_t      = sum_k gamma^k r_{t+k}                      returns_to_go
    G'_t     = G_t - b(s_t)                                rllab3.baselines
    loss     = -1/T sum_t log pi(a_t|s_t) G'_t             reinforce_loss
    theta   <- theta - lr * Adam(grad loss)                one update per episode

This is the learner that trains (the registry's ``algo=reinforce``). The Runner runs its loop
(:func:`rllab3.runner.train_episodes`) and calls :meth:`Reinforce.train_step`: one episode and
its update, through the backend ``algo.update`` names:

* ``autograd``, the reference (and a softmax policy's update): the episode played in numpy
  from the current weights (:meth:`Reinforce.play_episode`), then one batched forward of its
  states, ``loss.backward()`` and an Adam step (:meth:`Reinforce.autograd_update`);
* ``compiled``, the default for a Normal policy: the same maths in numba kernels
  (:mod:`rllab3.algorithms.reinforce_compiled`, tested against this file's loss), the lab
  CartPole's episode too, as a lockstep group of one seed, so a single run gives the same
  bytes as its seed in any vectorized sweep.

Both step this learner's own policy and Adam, which its checkpoint holds
(:mod:`rllab3.algorithms.reinforce_checkpoint`).

The lab's choices kept here (see ``docs/lab-setup.md``): Normal(mean, std=5) with the raw,
unclipped sample sent to the env (the env clips it) and its log-prob used; weights N(0, 1),
biases 0; Adam lr 5e-3; gamma 0.98; the best model is the one right after the update of the
episode with the strictly highest training return so far.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn
from torch.distributions import Categorical, Normal

from rllab3 import rundir as rd
from rllab3.algorithms import reinforce_checkpoint as ckpt
from rllab3.algorithms.reinforce_config import ReinforceUpdate
from rllab3.baselines import ValueBaseline, baseline_weights
from rllab3.checkpoint import CheckpointError, safe_torch_load
from rllab3.envs import is_bare_lab_cartpole, is_discrete, make_env
from rllab3.numerics import guard_finite, guard_finite_params
from rllab3.optim import adam_step
from rllab3.run_context import Counters, RunContext

MODEL_FORMAT = "rllab3-reinforce-policy/1"


# ----------------------------------------------------------------------------- the maths
def returns_to_go(rewards: np.ndarray, gamma: float) -> np.ndarray:
    """G_t = r_t + gamma * G_{t+1}, computed backwards in float64."""
    values = np.asarray(rewards, dtype=np.float64).tolist()  # python floats: a cheap loop
    out = [0.0] * len(values)
    running = 0.0
    for t in range(len(values) - 1, -1, -1):
        running = values[t] + gamma * running
        out[t] = running
    return np.array(out, dtype=np.float64)


def reinforce_loss(log_probs: torch.Tensor, weights: torch.Tensor) -> torch.Tensor:
    """-(1/T) sum_t log pi(a_t|s_t) G'_t: minimising it is the report's gradient ascent."""
    return -(log_probs * weights).mean()


_LOG_SQRT_2PI = math.log(math.sqrt(2 * math.pi))


@functools.cache
def _normal_constants(std: float, dtype: torch.dtype) -> tuple[float, float]:
    """2 * var and log(std) as ``Normal(loc, std).log_prob`` computes them: in torch ops of the
    mean's dtype on a broadcast vector of ``std`` (exactly representable as python floats)."""
    scale = torch.full((64,), std, dtype=dtype)
    return float((2 * scale**2)[0]), float(scale.log()[0])


def normal_log_prob(mean: torch.Tensor, std: float, actions: torch.Tensor) -> torch.Tensor:
    """log N(actions; mean, std^2) elementwise: ``torch.distributions.Normal.log_prob``'s own
    expression, op for op, so the same bits and gradient without a distribution object."""
    two_var, log_scale = _normal_constants(float(std), mean.dtype)
    return -((actions - mean) ** 2) / two_var - log_scale - _LOG_SQRT_2PI


def categorical_log_prob(logits: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
    """log softmax(logits)[a] per row: ``Categorical(logits=...).log_prob``'s ops, in one call."""
    log_pmf = logits - logits.logsumexp(dim=-1, keepdim=True)
    return log_pmf.gather(-1, actions.long().unsqueeze(-1)).squeeze(-1)


# ----------------------------------------------------------------------------- the policy
class Policy(nn.Module):
    """Linear(obs, h) -> ReLU -> Linear(h, out): a Normal's mean, or softmax logits.

    Discrete(n) actions: softmax over n logits. A Box action of any shape: a Normal per
    dimension (mean of size prod(shape), one shared ``std``), reshaped to ``action_shape`` when
    sent to the env. Observations of any shape are flattened (``obs_dim`` = their size).
    ``std`` is the Normal's standard deviation (the lab's code used 5; the report's text
    "sigma^2 = 5" means std = sqrt(5)). ``squash="tanh"`` bounds the mean to [-1, 1].
    """

    def __init__(
        self,
        obs_dim: int,
        n_actions: int | None,
        hidden_size: int = 64,
        init: str = "normal",
        std: float = 5.0,
        squash: str = "none",
        action_shape: tuple[int, ...] = (1,),
    ) -> None:
        super().__init__()
        self.discrete = n_actions is not None
        self.action_shape = () if self.discrete else tuple(int(d) for d in action_shape)
        self.action_dim = math.prod(self.action_shape)
        # One mean: the lab's (T,)-shaped path (a squeezed output), kept bit for bit.
        self.scalar = not self.discrete and self.action_dim == 1
        self.fc1 = nn.Linear(obs_dim, hidden_size)
        self.fc2 = nn.Linear(hidden_size, n_actions if self.discrete else self.action_dim)
        self.std = std
        self.squash = squash
        if init == "normal":  # the lab: normal_(0, 1) weights, zero biases
            for layer in (self.fc1, self.fc2):
                nn.init.normal_(layer.weight, 0.0, 1.0)
                nn.init.zeros_(layer.bias)

    @property
    def obs_dim(self) -> int:
        return self.fc1.in_features

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        out = self.fc2(torch.relu(self.fc1(obs)))
        if self.discrete:
            return out
        if self.scalar:
            out = out.squeeze(-1)
        return torch.tanh(out) if self.squash == "tanh" else out

    def distribution(self, obs: torch.Tensor) -> Normal | Categorical:
        out = self(obs)
        # No argument validation: a NaN parameter must reach the loss, where the NaN guard
        # stops the run with the episode it happened in (validation would raise elsewhere).
        if self.discrete:
            return Categorical(logits=out, validate_args=False)
        return Normal(out, self.std, validate_args=False)

    def log_prob(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """log pi(a_t|s_t) per step, ``(T,)``: a vector action's dimensions summed.

        The same values (bit for bit) and graph as ``self.distribution(obs).log_prob(actions)``,
        in closed form: no distribution object per update (the trainer's hot path).
        """
        out = self(obs)
        if self.discrete:
            return categorical_log_prob(out, actions)
        log_probs = normal_log_prob(out, self.std, actions.reshape(out.shape))
        return log_probs if self.scalar else log_probs.sum(-1)

    def numpy_forward(self, obs: np.ndarray) -> np.ndarray:
        """``forward`` without autograd, in numpy, for one state ``(d,)`` or a batch ``(n, d)``."""
        w1, b1 = self.fc1.weight.detach().numpy(), self.fc1.bias.detach().numpy()
        w2, b2 = self.fc2.weight.detach().numpy(), self.fc2.bias.detach().numpy()
        out = np.maximum(obs @ w1.T + b1, 0.0) @ w2.T + b2
        if self.discrete:
            return out
        if self.scalar:
            out = out[..., 0]
        return np.tanh(out) if self.squash == "tanh" else out

    def actor(
        self, rng: np.random.Generator, scalar: bool = True
    ) -> Callable[[np.ndarray], float | int | np.ndarray]:
        """A sampler ``obs -> action`` for one episode (no autograd; weights read once).

        Continuous: the raw Normal sample mean + std * N(0, 1); a python float for a 1-dim
        action if ``scalar`` (an env that takes one: the lab's CartPole, the fast path), else a
        float32 array of ``action_shape``. Discrete: a softmax draw. Observations of any shape
        are flattened. Valid until the next optimiser step changes the weights.
        """
        w1t = np.ascontiguousarray(self.fc1.weight.detach().numpy().T)
        b1 = self.fc1.bias.detach().numpy().copy()
        w2t = np.ascontiguousarray(self.fc2.weight.detach().numpy().T)
        b2 = self.fc2.bias.detach().numpy().copy()
        std, tanh = self.std, self.squash == "tanh"
        normal, uniform = rng.standard_normal, rng.random

        if self.discrete:

            def sample_discrete(obs: np.ndarray) -> int:
                logits = np.maximum(obs.reshape(-1) @ w1t + b1, 0.0) @ w2t + b2
                p = np.exp(logits - logits.max())
                return int(np.searchsorted(np.cumsum(p / p.sum()), uniform(), side="right"))

            return sample_discrete

        if not (self.scalar and scalar):
            shape, size = self.action_shape, self.action_dim

            def sample_vector(obs: np.ndarray) -> np.ndarray:
                mean = np.maximum(obs.reshape(-1) @ w1t + b1, 0.0) @ w2t + b2
                if tanh:
                    mean = np.tanh(mean)
                return (mean + std * normal(size)).astype(np.float32).reshape(shape)

            return sample_vector

        w2 = w2t[:, 0].copy()
        bias = float(b2[0])

        def sample_continuous(obs: np.ndarray) -> float:
            h = np.dot(obs, w1t)  # np.dot: the cheapest call for one small vector
            h += b1
            mean = float(np.dot(np.maximum(h, 0.0, out=h), w2)) + bias
            return (math.tanh(mean) if tanh else mean) + std * normal()

        return sample_continuous

    def deterministic_action(self, obs: np.ndarray) -> np.ndarray:
        """The test-time action for a batch: the mean (continuous, ``(n,)`` for a 1-dim action,
        else ``(n, *action_shape)``) or the argmax (discrete)."""
        obs = np.asarray(obs).reshape(len(obs), -1)
        out = self.numpy_forward(obs)
        if self.discrete:
            return out.argmax(-1)
        return out if self.scalar else out.reshape(len(obs), *self.action_shape)

    def spec(self) -> dict[str, Any]:
        return {
            "obs_dim": self.fc1.in_features,
            "hidden_size": self.fc1.out_features,
            "n_actions": self.fc2.out_features if self.discrete else None,
            "action_shape": None if self.discrete else list(self.action_shape),
            "std": self.std,
            "squash": self.squash,
        }


def save_policy(
    path: Path, policy: Policy, state_dict: dict[str, torch.Tensor], info: dict[str, Any]
) -> None:
    """A model file: the policy's spec and weights, loadable with ``weights_only=True``."""
    with rd.atomic_path(path) as tmp:
        torch.save(
            {"format": MODEL_FORMAT, "spec": policy.spec(), "state_dict": state_dict, "info": info},
            tmp,
        )


def load_policy(path: str | Path) -> Policy:
    """Rebuild a saved policy. Raises ``CheckpointError`` naming the file if it is not one."""
    data = safe_torch_load(path, expected_format=MODEL_FORMAT)
    spec = data.get("spec")
    if not isinstance(spec, dict):
        raise CheckpointError(f"{path}: holds no policy spec (obs_dim, n_actions, ...)")
    try:
        policy = Policy(
            spec["obs_dim"],
            spec["n_actions"],
            spec["hidden_size"],
            init="default",
            std=spec["std"],
            squash=spec["squash"],
            # models saved before vector actions were 1-dim: no action_shape in their spec
            action_shape=tuple(spec.get("action_shape") or (1,)),
        )
        policy.load_state_dict(data["state_dict"])
    except (RuntimeError, KeyError, TypeError, ValueError) as err:
        detail = " ".join(str(err).split())  # torch's message spans lines
        raise CheckpointError(
            f"{path}: spec and weights do not make a policy ({type(err).__name__}: {detail})"
        ) from None
    return policy


def _clone(state_dict: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    return {k: v.detach().clone() for k, v in state_dict.items()}


def load_actor(
    run: Any, rundir: rd.RunDir, which: str, trust: bool = False
) -> Callable[[np.ndarray], np.ndarray]:
    """The test-time policy (mean / argmax action) of a run's ``best`` or ``final`` model.

    The ``.pt`` file is read with ``weights_only=True`` whatever ``trust`` says.
    """
    return load_policy(rundir.model_path(which, ".pt")).deterministic_action


# ----------------------------------------------------------------------------- the learner
class Reinforce:
    """REINFORCE behind :class:`rllab3.runner.Runner`: one update per training episode.

    The Runner has seeded python, numpy and torch; :meth:`build` seeds the action sampler and
    the env with the run's seed, then builds the policy, its Adam (the one optimiser state,
    whichever backend steps it) and the value baseline's critic.
    """

    unit = "episode"
    selects_by_evaluation = False
    budget_key = "algo.episodes"
    resume_slack = 0

    def __init__(self, run: Any) -> None:
        self.run = run
        self.budget = run.algo.episodes
        self.best_return, self.best_episode = float("-inf"), -1
        self.best_state: dict[str, torch.Tensor] | None = None
        self.final_state: dict[str, torch.Tensor] | None = None

    # ---- building and restoring
    def build(self, ctx: RunContext) -> None:
        run, algo, base = self.run, self.run.algo, self.run.baseline
        self.rng = np.random.default_rng(run.seed)
        self.env = make_env(run.env)
        self.env.reset(seed=run.seed)
        self.env.action_space.seed(run.seed)
        obs_dim = math.prod(self.env.observation_space.shape)
        self.n_actions = int(self.env.action_space.n) if is_discrete(self.env) else None
        self.policy = Policy(
            obs_dim,
            self.n_actions,
            algo.policy.hidden_size,
            algo.policy.init.value,
            algo.policy.std,
            algo.policy.squash.value,
            action_shape=self.env.action_space.shape,
        )
        self.optimizer = torch.optim.Adam(self.policy.parameters(), lr=algo.lr)
        self.critic = (
            ValueBaseline(obs_dim, base.hidden_size, base.lr, base.epochs)
            if base.name == "value"
            else None
        )
        self.noise = None  # the compiled lab episode's draws ahead (a NoiseStream), once used
        self.compiled = None
        if not self.policy.discrete and algo.update == ReinforceUpdate.compiled:
            from rllab3.algorithms.reinforce_compiled import Lockstep
            from rllab3.algorithms.reinforce_kernels import load_kernels

            load_kernels()  # before the run's clock starts
            self.compiled = Lockstep(run)  # a group of one seed

    def restore(self, ctx: RunContext) -> Counters | None:
        saved = ckpt.load_reinforce_checkpoint(ctx.rundir)
        if saved is None:
            return None
        self.build(ctx)
        try:
            self.policy.load_state_dict(saved["policy"])
            self.optimizer.load_state_dict(saved["optimizer"])
            if self.critic is not None:
                self.critic.load_state(saved["critic"])
        except (RuntimeError, KeyError, ValueError, TypeError) as err:
            raise CheckpointError(
                f"{ctx.rundir.checkpoint_dir}: checkpoint does not fit this run's config ({err})"
            ) from None
        ckpt.set_rng_states(saved["rng"], self.rng, self.env)
        self.best_return, self.best_episode, self.best_state = saved["best"]
        return saved["counters"]

    def after_restore(self, ctx: RunContext) -> None:
        pass  # the checkpoint holds everything in memory; no file to put back

    def save_checkpoint(self, ctx: RunContext) -> None:
        guard_finite_params(self.policy, f"episode {ctx.counters.episodes - 1}")
        if self.noise is not None:
            self.noise.sync()  # the generator where the draws used leave it
        ckpt.save_reinforce_checkpoint(ctx.rundir, self, ctx.counters)

    # ---- training: one episode and its update (the Runner runs the loop around it)
    def train_step(self, ctx: RunContext) -> None:
        if self.compiled is not None:
            self.compiled.train_round([ctx])
            return
        states, actions, rewards = self.play_episode()
        loss, value_loss = self.autograd_update(ctx, states, actions, rewards)
        self.record(ctx, float(rewards.sum()), len(rewards), loss, value_loss)

    def play_episode(self) -> tuple[list[np.ndarray], list[Any], np.ndarray]:
        """One episode with the current policy, acting without autograd: its states, actions
        and rewards (the env's, failing step too)."""
        # The lab's CartPole takes plain float actions (the fast path)
        act = self.policy.actor(self.rng, scalar=is_bare_lab_cartpole(self.run.env))
        states: list[np.ndarray] = []
        actions: list[float | int | np.ndarray] = []
        rewards: list[float] = []
        add_state, add_action, add_reward = states.append, actions.append, rewards.append
        env_step = self.env.step
        obs, _ = self.env.reset()
        done = False
        while not done:  # the hot loop: bound methods, no attribute look-ups
            action = act(obs)
            add_state(obs)
            add_action(action)
            obs, reward, terminated, truncated, _ = env_step(action)
            add_reward(reward)
            done = terminated or truncated
        return states, actions, np.asarray(rewards, dtype=np.float64)

    def autograd_update(
        self, ctx: RunContext, states: list[np.ndarray], actions: list[Any], rewards: np.ndarray
    ) -> tuple[float, float | None]:
        """The reference update: G_t, the baseline's G'_t, one batched forward of the episode,
        autograd's gradient of the loss, one Adam step; then the critic's regression on G_t.
        The losses (policy, critic's or None). (np.array casts in the same round-to-nearest
        as the tensors' own casts.)"""
        algo, policy, critic = self.run.algo, self.policy, self.critic
        returns = returns_to_go(rewards, algo.gamma)
        states_t = torch.from_numpy(np.array(states, dtype=np.float32).reshape(len(rewards), -1))
        actions_t = torch.from_numpy(
            np.array(actions, dtype=np.int64 if policy.discrete else np.float32)
        )
        weights = baseline_weights(self.run.baseline, returns, states_t, critic)
        loss = reinforce_loss(
            policy.log_prob(states_t, actions_t), torch.from_numpy(weights.astype(np.float32))
        )
        loss_value = loss.item()
        guard_finite(loss_value, "loss", f"episode {ctx.counters.episodes}")
        self.optimizer.zero_grad()
        loss.backward()
        adam_step(self.optimizer)  # optimizer.step(), the same bits, less overhead
        value_loss = critic.update(states_t, returns) if critic is not None else None
        return loss_value, value_loss

    def record(
        self,
        ctx: RunContext,
        episode_return: float,
        length: int,
        loss: float,
        value_loss: float | None,
    ) -> None:
        """After an episode's update (either backend's): the lab's best-model rule (strictly
        higher), then the Runner's rows."""
        c = ctx.counters
        if episode_return > self.best_return:
            self.best_return, self.best_episode = episode_return, c.episodes
            self.best_state = _clone(self.policy.state_dict())
        timesteps = c.timesteps + length
        loss_row = {"timesteps": timesteps, "loss": loss}
        if value_loss is not None:
            loss_row["value_loss"] = value_loss
        ctx.losses(loss_row)
        ctx.episode(episode_return, length, timesteps, loss=loss)

    # ---- models, test, summary
    def save_models(self, ctx: RunContext) -> None:
        last = ctx.counters.episodes - 1
        guard_finite_params(self.policy, f"episode {last}")
        self.final_state = _clone(self.policy.state_dict())
        if self.best_state is None:
            self.best_state = self.final_state
        best_info = {"episode": self.best_episode, "train_return": self.best_return}
        save_policy(ctx.rundir.model_path("best", ".pt"), self.policy, self.best_state, best_info)
        save_policy(
            ctx.rundir.model_path("final", ".pt"), self.policy, self.final_state, {"episode": last}
        )

    def test_actor(self, ctx: RunContext, which: str) -> Callable[[np.ndarray], np.ndarray]:
        self.policy.load_state_dict(self.best_state if which == "best" else self.final_state)
        return self.policy.deterministic_action

    def summary(self, ctx: RunContext) -> dict[str, Any]:
        return {"best_episode": self.best_episode, "best_train_return": self.best_return}
