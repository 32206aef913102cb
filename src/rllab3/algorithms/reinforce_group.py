"""REINFORCE for a group of seeds in one process, in lockstep (``hydra/launcher=vectorized``).

S runs that differ only in their seed train together, one round at a time::

    every seed plays one episode with its own policy, env and noise     (acting: numpy / numba)
    each seed's loss and gradient from its own episode                   (compiled: numba)
    one Adam step over the stacked parameters                            (weights shaped (S, ...);
                                                                          elementwise: each
                                                                          seed's own Adam)
    each seed's rows, best model and checkpoints, as a single run's      (its own RunContext)

Each seed is still a :class:`~rllab3.algorithms.reinforce.Reinforce` learner behind its own
Runner: it builds (the same initial weights as alone), restores, checkpoints, saves its models
and is tested exactly as a single run, so every seed's run directory is a complete run. This
module only replaces ``learn``: it stacks the seeds' parameters and optimiser states, trains,
and writes each seed's slice back before a checkpoint and at the end. For a Normal policy (and
the value baseline's critic) each seed's gradient is computed step by step over its own
episode in a compiled kernel (:func:`~rllab3.algorithms.reinforce_group_jit.normal_policy_grads`,
:func:`~rllab3.algorithms.reinforce_group_jit.mse_critic_grads`): no padding and no sums across
seeds, so **a seed's numbers do not depend on its group** (which seeds, how many, how the
launcher split them): the same seed gives the same bytes in any group. Adam steps through
:func:`rllab3.optim.adam_step` (elementwise). A softmax policy's update goes through autograd
over the padded batch (and so does depend on its group).

What is and is not the same as training each seed alone:

* the same maths, initial weights, env transitions and random streams per seed (the lab
  CartPole's episodes run in a numba kernel whose physics is the env's bit for bit, its noise
  drawn from the seed's own generator exactly as the single run draws it);
* not the same bits: the kernel sums a seed's gradient in another order than torch's matrix
  products in the single run, so a seed's trajectory drifts from its single-run twin after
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

from rllab3.algorithms.reinforce import Reinforce
from rllab3.algorithms.reinforce_group_jit import (
    discounted_returns,
    load_kernels,
    mse_critic_grads,
    normal_policy_grads,
)
from rllab3.baselines import baseline_weights
from rllab3.checkpoint import NumericalError
from rllab3.config import ReinforceUpdate
from rllab3.envs import is_lab_cartpole
from rllab3.envs.cartpole import RESET_BOUND
from rllab3.optim import adam_step
from rllab3.progress import Progress


# ----------------------------------------------------------------------------- stacking
def stack_mlp(layers: Sequence[tuple[torch.nn.Linear, torch.nn.Linear]]) -> list[torch.Tensor]:
    """S two-layer MLPs as four leaf tensors: W1 (S, h, in), b1 (S, h), W2 (S, out, h), b2."""
    return [
        torch.stack(
            [getattr(pair[i // 2], "weight" if i % 2 == 0 else "bias").detach() for pair in layers]
        ).requires_grad_(True)
        for i in range(4)
    ]


def mlp_forward(params: Sequence[torch.Tensor], x: torch.Tensor) -> torch.Tensor:
    """Linear -> ReLU -> Linear for each seed: ``x`` (S, T, in) -> (S, T, out)."""
    w1, b1, w2, b2 = params
    hidden = torch.relu(torch.baddbmm(b1.unsqueeze(1), x, w1.transpose(1, 2)))
    return torch.baddbmm(b2.unsqueeze(1), hidden, w2.transpose(1, 2))


def stack_adam(
    params: list[torch.Tensor], optimizers: Sequence[torch.optim.Adam], singles: Sequence[list]
) -> torch.optim.Adam:
    """One Adam over the stacked ``params`` carrying each seed's moments and step count (the
    seeds of a lockstep set have made the same number of updates)."""
    group = optimizers[0].param_groups[0]
    stacked = torch.optim.Adam(
        params, lr=group["lr"], betas=group["betas"], eps=group["eps"], foreach=False
    )
    for j, p in enumerate(params):
        states = [opt.state.get(ps[j]) for opt, ps in zip(optimizers, singles, strict=True)]
        if all(states):
            steps = {float(s["step"]) for s in states}
            assert len(steps) == 1, f"seeds in lockstep at different Adam steps {steps}"
            stacked.state[p] = {
                "step": states[0]["step"].clone(),
                "exp_avg": torch.stack([s["exp_avg"] for s in states]),
                "exp_avg_sq": torch.stack([s["exp_avg_sq"] for s in states]),
            }
    return stacked


def unstack(
    params: list[torch.Tensor], opt: torch.optim.Adam, k: int, single: list, single_opt: Any
) -> None:
    """Seed ``k``'s slice of the stacked parameters and Adam state into its own module."""
    with torch.no_grad():
        for p, ps in zip(params, single, strict=True):
            ps.copy_(p[k])
            state = opt.state.get(p)
            if state:
                single_opt.state[ps] = {
                    "step": state["step"].clone(),
                    "exp_avg": state["exp_avg"][k].clone(),
                    "exp_avg_sq": state["exp_avg_sq"][k].clone(),
                }


# ----------------------------------------------------------------------------- acting
class NoiseStream:
    """A seed's N(0, 1) draws for the lab kernel, drawn ahead in chunks from its generator.

    A single run draws one ``standard_normal()`` per step; ``standard_normal(n)`` gives the
    same n numbers, so the kernel can be handed the next ``limit`` of them (:meth:`peek`)
    and the episode then uses the first ``length`` (:meth:`consume`). The generator runs ahead
    of what the episodes used; :meth:`sync` puts it exactly where the single run's would be
    (before a checkpoint reads it, and when the lockstep set ends).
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


@dataclass
class Episodes:
    """One round's S episodes, padded to the longest (T steps): states (S, T, obs), actions
    (S, T[, action_dim]), rewards (S, T; zero after an episode's end), lengths (S,)."""

    states: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    lengths: np.ndarray


# ----------------------------------------------------------------------------- the group
class ReinforceGroup:
    """``learn`` for S :class:`Reinforce` learners whose configs differ only in the seed."""

    def __init__(self, members: Sequence[Reinforce]) -> None:
        self.members = list(members)
        self.run = self.members[0].run

    @staticmethod
    def align_checkpoints(rundirs: Sequence[Any], resumed: Sequence[bool]) -> list[str]:
        """Before the seeds restore: the same episode for all of them where one checkpoint
        apart (:func:`rllab3.checkpoint.align_group_checkpoints`); a line per seed moved."""
        from rllab3.checkpoint import align_group_checkpoints

        return align_group_checkpoints(rundirs, resumed)

    def learn(
        self, ctxs: Sequence[Any], fail: Callable[[int], None], progress: bool = True
    ) -> None:
        """Train every seed to its budget (or a stop request). ``fail(k)``, called inside the
        ``except`` of seed ``k``'s error, ends that seed's run; the others go on. Seeds resumed
        at different episodes (a group killed while it wrote its checkpoints) train in lockstep
        sets of equal episode counts, one set after the other. ``progress``: the group's own
        display (off: each run's Runner shows its own)."""
        by_count: dict[int, list[int]] = {}
        for k, ctx in enumerate(ctxs):
            by_count.setdefault(ctx.counters.episodes, []).append(k)
        for _, ks in sorted(by_count.items()):
            _Lockstep(self, ks, ctxs, fail, progress).train()
            if ctxs[0].stopping and not ctxs[0].pruned:  # a stop request: every seed stops
                return


class CompiledReinforce(Reinforce):
    """One REINFORCE run (``python -m rllab3``, a joblib or SLURM job) trained as a group of
    one: the registry's REINFORCE learner.

    A Normal policy's run goes through the compiled rollout (the lab CartPole) and update of
    :class:`ReinforceGroup` with S = 1, the maths of :mod:`rllab3.algorithms.reinforce` (the
    kernels are tested against its autograd loss) at about twice the speed of its torch
    update on an episode's tiny batch; and since a seed's numbers do not depend on its group,
    a single run gives exactly the bytes the same seed gives in any vectorized sweep. A
    softmax policy trains with :meth:`Reinforce.learn` (its grouped update depends on the
    group), and so does ``algo.update=autograd``: reinforce.py's own loop, the reference the
    kernels are compared with. Building, checkpoints, models and the test are
    :class:`Reinforce`'s.
    """

    def build(self, ctx: Any) -> None:
        super().build(ctx)
        if self.compiled:
            load_kernels()

    @property
    def compiled(self) -> bool:
        """The compiled update (``algo.update=compiled``, a Normal policy), else autograd's."""
        return not self.policy.discrete and self.run.algo.update == ReinforceUpdate.compiled

    def learn(self, ctx: Any) -> None:
        if not self.compiled:
            super().learn(ctx)  # reinforce.py's loop: the torch update
            return
        ReinforceGroup([self]).learn([ctx], _reraise, progress=False)


def _reraise(k: int) -> None:
    """A single run's ``fail``: its error ends the run, as any learner's (the Runner's)."""
    raise  # called inside the except of the seed's error: re-raises it


class _Lockstep:
    """Seeds at the same episode count, trained round by round."""

    def __init__(
        self,
        group: ReinforceGroup,
        ks: list[int],
        ctxs: Sequence[Any],
        fail: Callable[[int], None],
        progress: bool = True,
    ) -> None:
        self.group, self.fail, self.show_progress = group, fail, progress
        self.run = group.run
        self.ks = list(ks)  # indices into group.members / ctxs, the live seeds
        self.ctxs = ctxs
        self.lab = is_lab_cartpole(self.run.env)
        self._stack()

    # ---- stacked state <-> the members' own modules
    def _stack(self) -> None:
        members = [self.group.members[k] for k in self.ks]
        self.policies = [m.policy for m in members]
        self.noise = [NoiseStream(m.rng) for m in members]
        self.params = stack_mlp([(p.fc1, p.fc2) for p in self.policies])
        self.opt = stack_adam(
            self.params,
            [m.optimizer for m in members],
            [list(p.parameters()) for p in self.policies],
        )
        self.critic_params = self.critic_opt = None
        if members[0].critic is not None:
            nets = [m.critic.net for m in members]
            self.critic_params = stack_mlp([(n[0], n[2]) for n in nets])
            self.critic_opt = stack_adam(
                self.critic_params,
                [m.critic.optimizer for m in members],
                [list(n.parameters()) for n in nets],
            )

    def _unstack(self, params_only: bool = False) -> None:
        if not params_only:
            for stream in self.noise:
                stream.sync()
        for k_local, k in enumerate(self.ks):
            m = self.group.members[k]
            if params_only:
                with torch.no_grad():
                    for p, ps in zip(self.params, m.policy.parameters(), strict=True):
                        ps.copy_(p[k_local])
                continue
            unstack(self.params, self.opt, k_local, list(m.policy.parameters()), m.optimizer)
            if self.critic_params is not None:
                unstack(
                    self.critic_params,
                    self.critic_opt,
                    k_local,
                    list(m.critic.net.parameters()),
                    m.critic.optimizer,
                )

    def _drop(self, failed: list[int]) -> None:
        """End the failed (or pruned) seeds' runs (a failure: inside its error's ``except``)
        and restack the rest."""
        self._unstack()
        for k in failed:
            self.ks.remove(k)
        if self.ks:
            self._stack()

    # ---- the loop
    def train(self) -> None:
        algo = self.run.algo
        first = self.ctxs[self.ks[0]]
        progress = Progress(
            algo.episodes,
            "episode",
            first.run.progress.value if self.show_progress else "off",
            desc=f"{len(self.ks)} seeds: ",
            line_every=algo.log_every,
            start=first.counters.episodes,
        )
        try:
            while self.ks and self.ctxs[self.ks[0]].counters.episodes < algo.episodes:
                episodes = self._play()
                steps = int(episodes.lengths.sum())
                self._update(episodes)
                pruned = [k for k in self.ks if self.ctxs[k].pruned]  # a tuning trial's verdict
                if pruned:
                    self._drop(pruned)
                if not self.ks:
                    break
                recent = [self.ctxs[k].counters.recent_returns for k in self.ks]
                mean = sum(sum(r) / len(r) for r in recent) / len(recent)  # shown, not written
                progress.update(1, env_steps=steps, mean_return=mean)
                lead = self.ctxs[self.ks[0]]
                if lead.checkpoint_due():  # the seeds share their episode count
                    self._unstack()
                    for k in self.ks:
                        self.ctxs[k].checkpoint()
                if lead.stopping:
                    break  # the Runner checkpoints each seed (after the unstack below)
        finally:
            progress.close()
            if self.ks:
                self._unstack()

    def _play(self) -> Episodes:
        return self._play_lab() if self.lab else self._play_envs()

    def _play_lab(self) -> Episodes:
        """The lab CartPole: every seed's episode in one compiled kernel call."""
        from rllab3.algorithms.reinforce_group_jit import lab_rollout

        members = [self.group.members[k] for k in self.ks]
        env0 = members[0].env.unwrapped
        limit, n = env0.max_episode_steps, len(self.ks)
        # Each env's start state from its own RNG, as its reset() draws it (the float64 state;
        # the env object itself is not stepped: the kernel plays the episode)
        start = np.stack(
            [m.env.unwrapped.np_random.uniform(-RESET_BOUND, RESET_BOUND, size=4) for m in members]
        )
        w1, b1, w2, b2 = (p.detach().numpy() for p in self.params)
        noise = np.stack([stream.peek(limit) for stream in self.noise])
        states = np.zeros((n, limit, 4), np.float32)
        actions = np.zeros((n, limit), np.float64)
        lengths = np.zeros(n, np.int64)
        lab_rollout(
            start,
            np.ascontiguousarray(w1.transpose(0, 2, 1)),
            b1,
            np.ascontiguousarray(w2[:, 0]),
            b2[:, 0].copy(),
            float(members[0].policy.std),
            members[0].policy.squash == "tanh",
            noise,
            limit,
            env0.max_force,
            states,
            actions,
            lengths,
        )
        for stream, length in zip(self.noise, lengths.tolist(), strict=True):
            stream.consume(length)  # one draw per step, as a single run draws them
        rewards = (np.arange(limit) < lengths[:, None]).astype(np.float64)  # +1 per step
        return self._trim(states, actions, rewards, lengths)

    def _play_envs(self) -> Episodes:
        """Any env: each seed's episode with its own env and sampler (the single run's loop);
        the batching is in the update."""
        members = [self.group.members[k] for k in self.ks]
        self._unstack(params_only=True)  # each member's policy acts with its current weights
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
        obs_dim = len(runs[0][0][0])
        discrete = members[0].policy.discrete
        act_shape = () if discrete else (members[0].policy.action_dim,)
        states = np.zeros((n, t_max, obs_dim), np.float32)
        actions = np.zeros((n, t_max, *act_shape), np.int64 if discrete else np.float64)
        rewards = np.zeros((n, t_max), np.float64)
        lengths = np.array([len(r[2]) for r in runs], np.int64)
        for i, (s, a, r) in enumerate(runs):
            states[i, : len(r)] = s
            actions[i, : len(r)] = np.asarray(a).reshape(len(r), *act_shape)
            rewards[i, : len(r)] = r
        return Episodes(states, actions, rewards, lengths)

    @staticmethod
    def _trim(
        states: np.ndarray, actions: np.ndarray, rewards: np.ndarray, lengths: np.ndarray
    ) -> Episodes:
        t_max = int(lengths.max())
        return Episodes(states[:, :t_max], actions[:, :t_max], rewards[:, :t_max], lengths)

    # ---- the update
    def _update(self, ep: Episodes) -> None:
        algo, base = self.run.algo, self.run.baseline
        policy0 = self.group.members[self.ks[0]].policy
        n, t_max = ep.rewards.shape
        mask = np.arange(t_max) < ep.lengths[:, None]
        returns = discounted_returns(ep.rewards, algo.gamma)
        weights = np.zeros((n, t_max), np.float64)
        values_loss = None
        critic_first = None
        lengths = ep.lengths.astype(np.int64)
        states = np.ascontiguousarray(ep.states, np.float32)
        if self.critic_params is not None:
            # V(s_t) before the critic's update: computed with its first epoch's gradient
            targets = returns.astype(np.float32)
            critic_first = mse_critic_grads(
                *_kernel_params(self.critic_params), states, targets, lengths
            )
            values = critic_first[1].astype(np.float64)
            weights = np.where(mask, returns - values, 0.0)
        else:
            for i, length in enumerate(ep.lengths):
                g = returns[i, :length]
                weights[i, :length] = baseline_weights(base, g, None, None)
        grads = None
        if policy0.discrete:  # autograd over the padded batch
            weights_t = torch.from_numpy(weights.astype(np.float32))
            lengths_t = torch.from_numpy(ep.lengths.astype(np.float32))
            out = mlp_forward(self.params, torch.from_numpy(states))
            actions = torch.from_numpy(ep.actions.astype(np.int64))
            log_probs = torch.log_softmax(out, -1).gather(-1, actions.unsqueeze(-1)).squeeze(-1)
            losses = -(log_probs * weights_t).sum(1) / lengths_t  # each seed's -(1/T) sum_t ...
        else:  # each seed's own episode, compiled: the same numbers in any group
            loss_np, *grads_np = normal_policy_grads(
                *_kernel_params(self.params),
                states,
                ep.actions.astype(np.float32).reshape(n, t_max, policy0.action_dim),
                weights.astype(np.float32),
                lengths,
                float(policy0.std),
                policy0.squash == "tanh",
            )
            losses, grads = torch.from_numpy(loss_np), _torch_grads(grads_np)
        loss_values = losses.detach().numpy().astype(np.float64)
        bad = [k for k, v in zip(self.ks, loss_values, strict=True) if not math.isfinite(v)]
        if bad:
            keep = [i for i, k in enumerate(self.ks) if k not in bad]
            for k, v in zip(self.ks, loss_values, strict=True):
                if k in bad:
                    try:
                        episode = self.ctxs[k].counters.episodes
                        raise NumericalError(
                            f"loss became {v} at episode {episode}; the run was stopped"
                        )
                    except NumericalError:
                        self.fail(k)
            self._drop(bad)
            if not self.ks:
                return
            ep = Episodes(ep.states[keep], ep.actions[keep], ep.rewards[keep], ep.lengths[keep])
            return self._update(ep)
        if grads is None:
            self.opt.zero_grad()
            losses.sum().backward()
        else:
            for p, grad in zip(self.params, grads, strict=True):  # what backward() would leave
                p.grad = grad
        adam_step(self.opt)
        if self.critic_params is not None:
            values_loss = self._update_critic(states, targets, lengths, critic_first)

        for i, k in enumerate(self.ks):
            m, ctx, length = self.group.members[k], self.ctxs[k], int(ep.lengths[i])
            episode_return = float(ep.rewards[i, :length].sum())
            c = ctx.counters
            if episode_return > m.best_return:
                m.best_return, m.best_episode = episode_return, c.episodes
                m.best_state = {
                    name: p[i].detach().clone()
                    for name, p in zip(
                        ("fc1.weight", "fc1.bias", "fc2.weight", "fc2.bias"),
                        self.params,
                        strict=True,
                    )
                }
            timesteps = c.timesteps + length
            row = {"timesteps": timesteps, "loss": float(loss_values[i])}
            if values_loss is not None:
                row["value_loss"] = float(values_loss[i])
            ctx.losses(row)
            ctx.episode(episode_return, length, timesteps, loss=float(loss_values[i]))

    def _update_critic(
        self, states: np.ndarray, targets: np.ndarray, lengths: np.ndarray, first: tuple
    ) -> np.ndarray:
        """``epochs`` full-batch Adam steps of each seed's MSE of V(s_t) to G_t (``first``: the
        first epoch's losses, values and gradient, already computed)."""
        mse = np.zeros(len(lengths))
        for epoch in range(self.run.baseline.epochs):
            if epoch == 0:
                mse, _, *grads = first
            else:
                mse, _, *grads = mse_critic_grads(
                    *_kernel_params(self.critic_params), states, targets, lengths
                )
            for p, grad in zip(self.critic_params, _torch_grads(grads), strict=True):
                p.grad = grad
            adam_step(self.critic_opt)
        return mse


def _kernel_params(params: Sequence[torch.Tensor]) -> tuple[np.ndarray, ...]:
    """The stacked MLP as the compiled kernels take it: W1 transposed to (S, in, hidden)."""
    w1, b1, w2, b2 = (p.detach().numpy() for p in params)
    return np.ascontiguousarray(w1.transpose(0, 2, 1)), b1, w2, b2


def _torch_grads(grads: Sequence[np.ndarray]) -> list[torch.Tensor]:
    """The kernels' gradients as each stacked parameter's ``.grad`` (W1 back to (S, h, in))."""
    gw1t, gb1, gw2, gb2 = grads
    gw1 = np.ascontiguousarray(gw1t.transpose(0, 2, 1))
    return [torch.from_numpy(g) for g in (gw1, gb1, gw2, gb2)]
