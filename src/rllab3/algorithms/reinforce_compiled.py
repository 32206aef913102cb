"""REINFORCE's compiled backend (``algo.update=compiled``): S seeds in lockstep, S = 1 a single run.

A round trains every seed's next episode with its own policy, env and noise::

    play each seed's episode                    the lab CartPole: one numba call for all seeds;
                                                any other env: each seed's own env and sampler
    G_t, and each seed's baseline weights G'_t  (the critic's V(s_t) compiled)
    each seed's loss and gradient               compiled, step by step over its own episode
    one Adam step over the stacked weights      each seed's own Adam (Adam is elementwise)
    each seed's critic, rows and best model     Reinforce.record, as the autograd update's

Each seed is a :class:`~rllab3.algorithms.reinforce.Reinforce` learner behind its own Runner.
Its policy's (and critic's) parameters and Adam moments are views of its slice of the stacked
tensors the kernels and the Adam step work on (:class:`SharedAdam`): its own modules and
optimiser are always current, nothing is copied back, and a checkpoint reads them directly.
The kernels (:mod:`rllab3.algorithms.reinforce_kernels`) take the seeds' weights stacked, but
compute each seed's gradient from its own episode alone (no padding, no sums across seeds):
**a seed's numbers do not depend on its group** (which seeds, how many, how the launcher split
them). A softmax policy's grouped update goes through autograd over the padded batch (and so does
depend on its group; a softmax single run uses reinforce.py's autograd update).

Not the same bits as ``algo.update=autograd``: the kernel sums a seed's gradient in another
order than torch's matrix products, so a seed's trajectory drifts from its autograd twin after
some episodes; over seeds the two are statistically indistinguishable
(``python benchmarks/vectorized.py fidelity``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from rllab3.algorithms.reinforce_checkpoint import align_group_checkpoints
from rllab3.algorithms.reinforce_kernels import (
    discounted_returns,
    lab_rollout,
    mse_critic_grads,
    normal_policy_grads,
)
from rllab3.baselines import baseline_weights
from rllab3.envs import is_bare_lab_cartpole
from rllab3.envs.cartpole import RESET_BOUND
from rllab3.numerics import NumericalError
from rllab3.optim import adam_step
from rllab3.progress import Progress
from rllab3.run_context import RunContext
from rllab3.runner import train_episodes

Layers = tuple[torch.nn.Linear, torch.nn.Linear]


# ----------------------------------------------------------------------------- stacking
def stack_mlp(layers: Sequence[Layers], grad: bool = False) -> list[torch.Tensor]:
    """S two-layer MLPs as four tensors (copies): W1 (S, h, in), b1 (S, h), W2 (S, out, h), b2;
    ``grad``: leaves that autograd differentiates."""
    return [
        torch.stack(
            [getattr(pair[i // 2], "weight" if i % 2 == 0 else "bias").detach() for pair in layers]
        ).requires_grad_(grad)
        for i in range(4)
    ]


def mlp_forward(params: Sequence[torch.Tensor], x: torch.Tensor) -> torch.Tensor:
    """Linear -> ReLU -> Linear for each seed: ``x`` (S, T, in) -> (S, T, out)."""
    w1, b1, w2, b2 = params
    hidden = torch.relu(torch.baddbmm(b1.unsqueeze(1), x, w1.transpose(1, 2)))
    return torch.baddbmm(b2.unsqueeze(1), hidden, w2.transpose(1, 2))


def _kernel_params(params: Sequence[torch.Tensor]) -> tuple[np.ndarray, ...]:
    """The stacked MLP as the compiled kernels take it: W1 transposed to (S, in, hidden)."""
    w1, b1, w2, b2 = (p.detach().numpy() for p in params)
    return np.ascontiguousarray(w1.transpose(0, 2, 1)), b1, w2, b2


def _torch_grads(grads: Sequence[np.ndarray]) -> list[torch.Tensor]:
    """The kernels' gradients as stacked tensors shaped as :func:`stack_mlp`'s (W1 (S, h, in))."""
    gw1t, gb1, gw2, gb2 = grads
    gw1 = np.ascontiguousarray(gw1t.transpose(0, 2, 1))
    return [torch.from_numpy(g) for g in (gw1, gb1, gw2, gb2)]


class SharedAdam:
    """S seeds' modules and their Adam optimisers as slices of stacked tensors: each seed's
    parameters and moments become views of its slice, so one Adam step over the stacks steps
    every seed's own module and optimiser in place (elementwise: each seed's own update), with
    nothing to copy back. Made when a lockstep set starts (after any restore) and again when a
    seed leaves it."""

    def __init__(self, modules: Sequence[torch.nn.Module], optimizers: Sequence[Any]) -> None:
        self.optimizers = list(optimizers)
        self.slots = [list(m.parameters()) for m in modules]  # [seed][parameter]
        self.params = []
        with torch.no_grad():
            for j in range(len(self.slots[0])):
                stacked = torch.stack([ps[j].detach() for ps in self.slots])
                for k, ps in enumerate(self.slots):
                    ps[j].data = stacked[k]
                self.params.append(stacked)
        group = self.optimizers[0].param_groups[0]
        self.adam = torch.optim.Adam(
            self.params, lr=group["lr"], betas=group["betas"], eps=group["eps"], foreach=False
        )
        self._share_state()

    def _share_state(self) -> None:
        """The stacked moments and step count from the seeds' own (none before the first
        step), then each seed's optimiser state made views of its slice."""
        for j, p in enumerate(self.params):
            pairs = list(zip(self.optimizers, self.slots, strict=True))
            states = [opt.state.get(ps[j]) for opt, ps in pairs]
            if p not in self.adam.state:
                if not all(states):
                    continue  # a fresh start: the first step creates the state
                steps = {float(s["step"]) for s in states}
                assert len(steps) == 1, f"seeds in lockstep at different Adam steps {steps}"
                self.adam.state[p] = {
                    "step": states[0]["step"].clone(),
                    "exp_avg": torch.stack([s["exp_avg"] for s in states]),
                    "exp_avg_sq": torch.stack([s["exp_avg_sq"] for s in states]),
                }
            shared = self.adam.state[p]
            for k, (opt, ps) in enumerate(pairs):
                opt.state[ps[j]] = {
                    "step": shared["step"],  # one count for the set, stepped in place
                    "exp_avg": shared["exp_avg"][k],
                    "exp_avg_sq": shared["exp_avg_sq"][k],
                }

    def step(self, grads: Sequence[torch.Tensor]) -> None:
        """One Adam step of every seed from its slice of the stacked gradients."""
        first = not self.adam.state
        for p, grad in zip(self.params, grads, strict=True):
            p.grad = grad  # what backward() would leave
        adam_step(self.adam)
        if first:
            self._share_state()


def _policy_layers(members: Sequence[Any]) -> list[Layers]:
    return [(m.policy.fc1, m.policy.fc2) for m in members]


# ----------------------------------------------------------------------------- acting
class NoiseStream:
    """A seed's N(0, 1) draws for the lab kernel, drawn ahead in chunks from its generator.

    A single run draws one ``standard_normal()`` per step; ``standard_normal(n)`` gives the
    same n numbers, so the kernel can be handed the next ``limit`` of them (:meth:`peek`)
    and the episode then uses the first ``length`` (:meth:`consume`). The generator runs ahead
    of what the episodes used; :meth:`sync` puts it exactly where the draws used leave it
    (before a checkpoint reads it).
    """

    CHUNK = 4096

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self._start = rng.bit_generator.state
        self._buffer = np.empty(0)
        self._pos = self._used = 0

    def peek(self, n: int) -> np.ndarray:
        if self._pos + n > len(self._buffer):
            more = self.rng.standard_normal(max(n, self.CHUNK))
            self._buffer = np.concatenate([self._buffer[self._pos :], more])
            self._pos = 0
        return self._buffer[self._pos : self._pos + n]

    def consume(self, n: int) -> None:
        self._pos += n
        self._used += n

    def sync(self) -> None:
        self.rng.bit_generator.state = self._start
        self.rng.standard_normal(self._used)
        self.__init__(self.rng)


def _noise(member: Any) -> NoiseStream:
    """The member's stream, made at its first compiled episode (after any restore)."""
    if member.noise is None:
        member.noise = NoiseStream(member.rng)
    return member.noise


@dataclass
class Episodes:
    """One round's S episodes, padded to the longest (T steps): states (S, T, obs), actions
    (S, T[, action_dim]), rewards (S, T; zero after an episode's end), lengths (S,)."""

    states: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    lengths: np.ndarray

    def subset(self, keep: list[int]) -> Episodes:
        return Episodes(
            self.states[keep], self.actions[keep], self.rewards[keep], self.lengths[keep]
        )


def play_lab(members: Sequence[Any], weights: Sequence[torch.Tensor]) -> Episodes:
    """The lab CartPole: every seed's episode in one compiled kernel call (``weights``: the
    policies' stacked)."""
    env0, policy0 = members[0].env.unwrapped, members[0].policy
    limit, n = env0.max_episode_steps, len(members)
    # Each env's start state from its own RNG, as its reset() draws it (the float64 state;
    # the env object itself is not stepped: the kernel plays the episode)
    start = np.stack(
        [m.env.unwrapped.np_random.uniform(-RESET_BOUND, RESET_BOUND, size=4) for m in members]
    )
    w1t, b1, w2, b2 = _kernel_params(weights)
    streams = [_noise(m) for m in members]
    noise = np.stack([stream.peek(limit) for stream in streams])
    states = np.zeros((n, limit, 4), np.float32)
    actions = np.zeros((n, limit), np.float64)
    lengths = np.zeros(n, np.int64)
    lab_rollout(
        start, w1t, b1, np.ascontiguousarray(w2[:, 0]), b2[:, 0].copy(),
        float(policy0.std), policy0.squash == "tanh", noise, limit, env0.max_force,
        states, actions, lengths,
    )  # fmt: skip
    for stream, length in zip(streams, lengths.tolist(), strict=True):
        stream.consume(length)  # one draw per step, as a single run draws them
    t_max = int(lengths.max())
    rewards = (np.arange(t_max) < lengths[:, None]).astype(np.float64)  # +1 per step
    return Episodes(states[:, :t_max], actions[:, :t_max], rewards, lengths)


def play_envs(members: Sequence[Any]) -> Episodes:
    """Any env: each seed's episode with its own env and sampler (the batching is in the
    update), padded into one :class:`Episodes`."""
    runs = []
    for m in members:
        obs, _ = m.env.reset()
        act = m.policy.actor(m.rng, scalar=False)
        states, actions, rewards, done = [], [], [], False
        while not done:
            action = act(obs)
            states.append(np.asarray(obs, np.float32).reshape(-1))
            actions.append(action)
            obs, reward, terminated, truncated, _ = m.env.step(action)
            rewards.append(float(reward))
            done = terminated or truncated
        runs.append((states, actions, rewards))
    n, t_max = len(runs), max(len(r[2]) for r in runs)
    policy0 = members[0].policy
    act_shape = () if policy0.discrete else (policy0.action_dim,)
    ep = Episodes(
        np.zeros((n, t_max, len(runs[0][0][0])), np.float32),
        np.zeros((n, t_max, *act_shape), np.int64 if policy0.discrete else np.float64),
        np.zeros((n, t_max), np.float64),
        np.array([len(r[2]) for r in runs], np.int64),
    )
    for i, (s, a, r) in enumerate(runs):
        ep.states[i, : len(r)] = s
        ep.actions[i, : len(r)] = np.asarray(a).reshape(len(r), *act_shape)
        ep.rewards[i, : len(r)] = r
    return ep


# ----------------------------------------------------------------------------- the round
class Lockstep:
    """The compiled backend's round for seeds at the same episode count (their configs differ
    only in the seed). ``fail(ctx)``, called inside the ``except`` of that seed's error, ends its
    run and the others go on (None: the error propagates, a single run's). ``progress``: the
    group's display (None: each run's Runner shows its own)."""

    def __init__(
        self,
        run: Any,
        fail: Callable[[RunContext], None] | None = None,
        progress: Progress | None = None,
    ) -> None:
        self.run, self.fail, self.progress = run, fail, progress
        self.lab = is_bare_lab_cartpole(run.env)
        self._live: list[Any] = []
        self.policies: SharedAdam | None = None
        self.critics: SharedAdam | None = None

    def share(self, members: list[Any]) -> None:
        """The live seeds' :class:`SharedAdam` stacks, made at their first round and again when
        one of them leaves."""
        if members == self._live:
            return
        self._live = members
        self.policies = SharedAdam([m.policy for m in members], [m.optimizer for m in members])
        self.critics = None
        if members[0].critic is not None:
            nets = [m.critic.net for m in members]
            self.critics = SharedAdam(nets, [m.critic.optimizer for m in members])

    def train_round(self, ctxs: list[RunContext]) -> list[RunContext]:
        """Each seed's next episode and its update; returns the seeds still live."""
        members = [ctx.learner for ctx in ctxs]
        self.share(members)
        episodes = play_lab(members, self.policies.params) if self.lab else play_envs(members)
        live = [ctx for ctx in self.update(ctxs, episodes) if not ctx.pruned]  # a trial's verdict
        if live and self.progress is not None:
            recent = [ctx.counters.recent_returns for ctx in live]
            mean = sum(sum(r) / len(r) for r in recent) / len(recent)  # shown, not written
            self.progress.update(1, env_steps=int(episodes.lengths.sum()), mean_return=mean)
        return live

    def update(self, ctxs: list[RunContext], ep: Episodes) -> list[RunContext]:
        """Every seed's update from its episode, then its rows; a seed whose loss is not finite
        fails and the rest update without it. Returns the seeds that updated."""
        members = [ctx.learner for ctx in ctxs]
        self.share(members)
        returns = discounted_returns(ep.rewards, self.run.algo.gamma)
        states = np.ascontiguousarray(ep.states, np.float32)
        targets = returns.astype(np.float32)  # the critic's: the discounted G_t
        weights, critic_first = self.baseline_weights(ep, returns, states, targets)
        losses, grads = self.policy_gradient(members, ep, states, weights)
        bad = [i for i, v in enumerate(losses.tolist()) if not math.isfinite(v)]
        if bad:
            self.fail_non_finite([ctxs[i] for i in bad], losses[bad])
            keep = [i for i in range(len(ctxs)) if i not in bad]
            return self.update([ctxs[i] for i in keep], ep.subset(keep)) if keep else []
        self.policies.step(grads)
        value_losses = self.update_critic(states, targets, ep.lengths, critic_first)
        for i, (ctx, m) in enumerate(zip(ctxs, members, strict=True)):
            length = int(ep.lengths[i])
            value_loss = None if value_losses is None else float(value_losses[i])
            m.record(ctx, float(ep.rewards[i, :length].sum()), length, float(losses[i]), value_loss)
        return ctxs

    def baseline_weights(
        self,
        ep: Episodes,
        returns: np.ndarray,
        states: np.ndarray,
        targets: np.ndarray,
    ) -> tuple[np.ndarray, tuple | None]:
        """Each seed's G'_t (zero after its episode's end); with a critic, G_t - V(s_t), V from
        the critic's first-epoch kernel call (its losses, values and gradient, returned too)."""
        if self.critics is None:
            weights = np.zeros_like(returns)
            for i, length in enumerate(ep.lengths):
                weights[i, :length] = baseline_weights(
                    self.run.baseline, returns[i, :length], None, None
                )
            return weights, None
        first = mse_critic_grads(*_kernel_params(self.critics.params), states, targets, ep.lengths)
        mask = np.arange(returns.shape[1]) < ep.lengths[:, None]
        return np.where(mask, returns - first[1].astype(np.float64), 0.0), first

    def policy_gradient(
        self, members: Sequence[Any], ep: Episodes, states: np.ndarray, weights: np.ndarray
    ) -> tuple[np.ndarray, list[torch.Tensor]]:
        """Each seed's loss -(1/T) sum_t log pi(a_t|s_t) G'_t (S,) and its gradient, stacked."""
        policy0 = members[0].policy
        if policy0.discrete:  # autograd over the padded batch, from a copy of the weights
            params = stack_mlp(_policy_layers(members), grad=True)
            out = mlp_forward(params, torch.from_numpy(states))
            actions = torch.from_numpy(ep.actions.astype(np.int64))
            log_probs = torch.log_softmax(out, -1).gather(-1, actions.unsqueeze(-1)).squeeze(-1)
            weights_t = torch.from_numpy(weights.astype(np.float32))
            losses = -(log_probs * weights_t).sum(1) / torch.from_numpy(
                ep.lengths.astype(np.float32)
            )
            losses.sum().backward()
            return losses.detach().numpy().astype(np.float64), [p.grad for p in params]
        n, t_max = weights.shape
        losses, *grads = normal_policy_grads(  # each seed's own episode: the same in any group
            *_kernel_params(self.policies.params),
            states,
            ep.actions.astype(np.float32).reshape(n, t_max, policy0.action_dim),
            weights.astype(np.float32),
            ep.lengths,
            float(policy0.std),
            policy0.squash == "tanh",
        )
        return losses.astype(np.float64), _torch_grads(grads)

    def fail_non_finite(self, ctxs: list[RunContext], losses: np.ndarray) -> None:
        """End each seed whose loss is NaN or inf, as the autograd update's guard would."""
        for ctx, loss in zip(ctxs, losses.tolist(), strict=True):
            try:
                episode = ctx.counters.episodes
                raise NumericalError(
                    f"loss became {loss} at episode {episode}; the run was stopped"
                )
            except NumericalError:
                if self.fail is None:
                    raise
                self.fail(ctx)

    def update_critic(
        self,
        states: np.ndarray,
        targets: np.ndarray,
        lengths: np.ndarray,
        first: tuple | None,
    ) -> np.ndarray | None:
        """``epochs`` full-batch Adam steps of each seed's MSE of V(s_t) to G_t (``first``: the
        first epoch's losses, values and gradient, already computed); the last MSEs."""
        if first is None:
            return None
        mse = first[0]
        for epoch in range(self.run.baseline.epochs):
            if epoch > 0:
                params = _kernel_params(self.critics.params)
                first = mse_critic_grads(*params, states, targets, lengths)
            mse, _, *grads = first
            self.critics.step(_torch_grads(grads))
        return mse


# ----------------------------------------------------------------------------- the group
class ReinforceGroup:
    """S :class:`~rllab3.algorithms.reinforce.Reinforce` learners whose configs differ only in
    the seed, trained in one process (``hydra/launcher=vectorized``): the registry's group."""

    def __init__(self, members: Sequence[Any]) -> None:
        self.members = list(members)
        self.run = self.members[0].run

    @staticmethod
    def align_checkpoints(rundirs: Sequence[Any], resumed: Sequence[bool]) -> list[str]:
        """Before the seeds restore: the same episode for all of them where one checkpoint
        apart (:func:`~rllab3.algorithms.reinforce_checkpoint.align_group_checkpoints`)."""
        return align_group_checkpoints(rundirs, resumed)

    def learn(self, ctxs: list[RunContext], fail: Callable[[int], None]) -> None:
        """Train every seed to its budget (or a stop request). ``fail(k)``, called inside the
        ``except`` of seed ``k``'s error, ends that seed's run; the others go on. Seeds resumed
        at different episodes (a group killed while it wrote its checkpoints) train in lockstep
        sets of equal episode counts, one set after the other."""
        by_count: dict[int, list[RunContext]] = {}
        for ctx in ctxs:
            by_count.setdefault(ctx.counters.episodes, []).append(ctx)
        for _, live in sorted(by_count.items()):
            self._train_set(live, lambda ctx: fail(ctxs.index(ctx)))
            if ctxs[0].stopping and not ctxs[0].pruned:  # a stop request: every seed stops
                return

    def _train_set(self, ctxs: list[RunContext], fail: Callable[[RunContext], None]) -> None:
        algo, first = self.run.algo, ctxs[0]
        progress = Progress(
            algo.episodes,
            "episode",
            first.run.progress.value,
            desc=f"{len(ctxs)} seeds: ",
            line_every=algo.log_every,
            start=first.counters.episodes,
        )
        try:
            train_episodes(ctxs, Lockstep(self.run, fail, progress).train_round)
        finally:
            progress.close()
