"""PPO in one file, CleanRL style, on the native batched env (``gym.make_vec``).

::

    python -m agents.ppo_cleanrl --env-id SoftSoil/LAV8x8-DrySand-v0 --total-timesteps 1000000 --out runs/cleanrl
    python -m agents.evaluate --policy runs/cleanrl --env SoftSoil/LAV8x8-DrySand-v0 --out runs/cleanrl/eval

For people who read and change the algorithm itself rather than configure SB3: the
whole of PPO is below (after CleanRL's ``ppo_continuous_action.py``), on Gymnasium 1.x
vector conventions:

* envs: ``gym.make_vec(id, num_envs, vectorization_mode="vector_entry_point")`` (all
  vehicles in one compiled call per substep), wrapped in Gymnasium's own vector
  wrappers: ``RecordEpisodeStatistics``, ``NormalizeObservation``, ``NormalizeReward``.
* autoreset ``NEXT_STEP``: the step after an episode ends only resets that sub-env
  (reward 0, its action ignored). Those steps are kept out of the loss (``valid``
  mask), and because ``NEXT_STEP`` returns the final observation at the end of an
  episode, a time-limit truncation is bootstrapped from its value, as it should be
  (CleanRL's scripts treat it as a termination).
* the action mean can be ``tanh``-bounded (``--bounded-mean``, see :mod:`agents.nets`
  for why: a torque whose mean sits past the limit gets no gradient back below it).

Writes ``OUT/agent.pt`` (network weights and the observation normalisation), ``OUT/meta.json``
(the arguments, versions, steps) and ``OUT/progress.csv`` (per update: steps, mean
episode return and distance of the episodes finished in it, losses). The same seed
gives the same ``agent.pt``, bit for bit, on the same machine and library versions.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import torch
from torch import nn

from agents.common import (
    CLEANRL_ALGO,
    DEFAULT_ENV_ID,
    META_FILE,
    AgentError,
    CliParser,
    cli_error,
    gym_make_kwargs,
    parse_key_values,
)

PROG = "ppo_cleanrl"
AGENT_FILE, PROGRESS_FILE = "agent.pt", "progress.csv"


@dataclass
class Args:
    """The hyperparameters (CleanRL's names); defaults as in ``configs/agents/ppo_dry_sand.yaml``."""

    env_id: str = DEFAULT_ENV_ID
    env_kwargs: dict[str, Any] = field(default_factory=lambda: {"slip_weight": 10.0})
    seed: int = 1
    total_timesteps: int = 1_000_000
    num_envs: int = 8
    num_steps: int = 256
    """Steps per env per update."""
    learning_rate: float = 3e-4
    anneal_lr: bool = True
    gamma: float = 0.99
    gae_lambda: float = 0.95
    num_minibatches: int = 8
    update_epochs: int = 10
    clip_coef: float = 0.2
    ent_coef: float = 0.0
    vf_coef: float = 0.5
    max_grad_norm: float = 0.5
    log_std_init: float = -1.0
    hidden: int = 64
    bounded_mean: bool = False
    """``tanh`` on the action mean."""

    def check(self) -> None:
        """Raises AgentError naming the first bad value."""
        ints = ("seed", "total_timesteps", "num_envs", "num_steps", "num_minibatches", "update_epochs", "hidden")
        for name in ints:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < (0 if name == "seed" else 1):
                raise AgentError(f"--{name.replace('_', '-')} {v!r}: expected a whole number "
                                 f"{'>= 0' if name == 'seed' else '>= 1'}")
        for name, lo, hi in (("learning_rate", 0.0, 1.0), ("gamma", 0.0, 1.0), ("gae_lambda", 0.0, 1.0),
                             ("clip_coef", 0.0, 10.0), ("ent_coef", 0.0, 10.0), ("vf_coef", 0.0, 100.0),
                             ("max_grad_norm", 0.0, 1e3), ("log_std_init", -10.0, 2.0)):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and lo <= v <= hi):
                raise AgentError(f"--{name.replace('_', '-')} {v!r}: expected a number in [{lo}, {hi}]")
        if (self.num_envs * self.num_steps) % self.num_minibatches:
            raise AgentError(f"--num-minibatches {self.num_minibatches}: must divide num_envs x num_steps = "
                             f"{self.num_envs * self.num_steps}")

    @property
    def batch_size(self) -> int:
        return self.num_envs * self.num_steps

    @property
    def num_iterations(self) -> int:
        return max(1, self.total_timesteps // self.batch_size)


def _layer(n_in: int, n_out: int, std: float = math.sqrt(2.0)) -> nn.Linear:
    layer = nn.Linear(n_in, n_out)
    nn.init.orthogonal_(layer.weight, std)
    nn.init.constant_(layer.bias, 0.0)
    return layer


class Agent(nn.Module):
    """Separate actor and critic MLPs (tanh), a state-independent log standard deviation."""

    def __init__(self, n_obs: int, n_act: int, hidden: int = 64, log_std_init: float = -1.0,
                 bounded_mean: bool = False) -> None:
        super().__init__()
        self.critic = nn.Sequential(_layer(n_obs, hidden), nn.Tanh(), _layer(hidden, hidden), nn.Tanh(),
                                    _layer(hidden, 1, std=1.0))
        mean: list[nn.Module] = [_layer(n_obs, hidden), nn.Tanh(), _layer(hidden, hidden), nn.Tanh(),
                                 _layer(hidden, n_act, std=0.01)]
        self.actor_mean = nn.Sequential(*mean, *([nn.Tanh()] if bounded_mean else []))
        self.actor_logstd = nn.Parameter(torch.full((1, n_act), float(log_std_init)))

    def value(self, x: torch.Tensor) -> torch.Tensor:
        return self.critic(x).squeeze(-1)

    def dist(self, x: torch.Tensor) -> torch.distributions.Normal:
        mean = self.actor_mean(x)
        return torch.distributions.Normal(mean, self.actor_logstd.expand_as(mean).exp())


def make_envs(args: Args) -> Any:
    """The batched env with Gymnasium's vector wrappers (statistics, observation and reward normalisation)."""
    import gymnasium as gym

    import softsoil_env  # noqa: F401  (registers the ids)

    kw = gym_make_kwargs(args.env_kwargs)
    try:
        envs = gym.make_vec(args.env_id, num_envs=args.num_envs, vectorization_mode="vector_entry_point", **kw)
    except gym.error.Error as err:
        raise AgentError(f"--env-id {args.env_id!r}: {err}") from None
    except (TypeError, ValueError) as err:
        raise AgentError(f"--env-id {args.env_id!r} with env kwargs {args.env_kwargs!r}: {err}") from None
    envs = gym.wrappers.vector.RecordEpisodeStatistics(envs)
    envs = gym.wrappers.vector.NormalizeObservation(envs)
    return gym.wrappers.vector.NormalizeReward(envs, gamma=args.gamma)


def advantages(rewards: torch.Tensor, values: torch.Tensor, next_values: torch.Tensor, terminated: torch.Tensor,
               done: torch.Tensor, gamma: float, gae_lambda: float) -> torch.Tensor:
    """GAE over a rollout of shape (steps, envs).

    ``next_values[t]`` is the value of the observation after step t (the final one
    when the episode ended there); ``terminated`` stops the bootstrap, ``done``
    (terminated or truncated) stops the accumulation across episodes.
    """
    adv = torch.zeros_like(rewards)
    last = torch.zeros_like(rewards[0])
    for t in reversed(range(rewards.shape[0])):
        delta = rewards[t] + gamma * next_values[t] * (1.0 - terminated[t]) - values[t]
        last = delta + gamma * gae_lambda * (1.0 - done[t]) * last
        adv[t] = last
    return adv


def _obs_rms(envs: Any) -> Any:
    """The ``NormalizeObservation`` wrapper's running statistics."""
    import gymnasium as gym

    e = envs
    while not isinstance(e, gym.wrappers.vector.NormalizeObservation):
        e = e.env
    return e.obs_rms


def train(args: Args, out: str | Path, log: Any = None) -> dict[str, Any]:
    """Run PPO; write ``agent.pt``, ``meta.json`` and ``progress.csv`` into ``out``. Returns the meta."""
    args.check()
    log = log or sys.stderr
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(args.seed)
    torch.set_num_threads(1)
    envs = make_envs(args)
    n_obs = int(np.prod(envs.single_observation_space.shape))
    n_act = int(np.prod(envs.single_action_space.shape))
    agent = Agent(n_obs, n_act, args.hidden, args.log_std_init, args.bounded_mean)
    optimizer = torch.optim.Adam(agent.parameters(), lr=args.learning_rate, eps=1e-5)
    low = torch.as_tensor(envs.single_action_space.low)
    high = torch.as_tensor(envs.single_action_space.high)

    S, N = args.num_steps, args.num_envs
    obs_buf = torch.zeros((S, N, n_obs))
    act_buf = torch.zeros((S, N, n_act))
    logp_buf, rew_buf, val_buf = (torch.zeros((S, N)) for _ in range(3))
    term_buf, done_buf, valid_buf = (torch.zeros((S, N)) for _ in range(3))

    next_obs_np, _ = envs.reset(seed=args.seed)
    next_obs = torch.as_tensor(next_obs_np, dtype=torch.float32)
    resetting = torch.zeros(N)  # 1 where this step only resets the sub-env (NEXT_STEP autoreset)
    steps, t0, rows = 0, time.perf_counter(), []
    for it in range(1, args.num_iterations + 1):
        if args.anneal_lr:
            optimizer.param_groups[0]["lr"] = args.learning_rate * (1.0 - (it - 1.0) / args.num_iterations)
        returns, distances = [], []
        for t in range(S):
            obs_buf[t], valid_buf[t] = next_obs, 1.0 - resetting
            with torch.no_grad():
                d = agent.dist(next_obs)
                action = d.sample()
                logp_buf[t], val_buf[t] = d.log_prob(action).sum(-1), agent.value(next_obs)
            act_buf[t] = action
            o, r, term, trunc, info = envs.step(torch.clamp(action, low, high).numpy())
            steps += N
            next_obs = torch.as_tensor(o, dtype=torch.float32)
            rew_buf[t] = torch.as_tensor(r, dtype=torch.float32)
            term_buf[t] = torch.as_tensor(term, dtype=torch.float32)
            done = np.logical_or(term, trunc)
            done_buf[t] = torch.as_tensor(done, dtype=torch.float32)
            resetting = done_buf[t].clone()
            if "episode" in info:
                for i in np.flatnonzero(info["_episode"]):
                    returns.append(float(info["episode"]["r"][i]))
                    distances.append(float(info["position_m"][i]))

        # The value after step t is the value at step t + 1 (at an episode's end, of its final
        # observation: NEXT_STEP feeds it to the reset-only step), and after the last step, of next_obs.
        with torch.no_grad():
            nval = torch.cat((val_buf[1:], agent.value(next_obs)[None]))
        adv = advantages(rew_buf, val_buf, nval, term_buf, done_buf, args.gamma, args.gae_lambda)
        ret = adv + val_buf
        keep = valid_buf.reshape(-1) > 0
        b_obs, b_act = obs_buf.reshape(-1, n_obs)[keep], act_buf.reshape(-1, n_act)[keep]
        b_logp, b_adv, b_ret = logp_buf.reshape(-1)[keep], adv.reshape(-1)[keep], ret.reshape(-1)[keep]
        n = int(keep.sum())
        mb = max(1, n // args.num_minibatches)
        gen = torch.Generator().manual_seed(args.seed * 100_003 + it)
        clip_fracs, pg_loss, v_loss = [], torch.zeros(()), torch.zeros(())
        for _ in range(args.update_epochs):
            order = torch.randperm(n, generator=gen)
            for start in range(0, n - mb + 1, mb):
                idx = order[start:start + mb]
                d = agent.dist(b_obs[idx])
                ratio = (d.log_prob(b_act[idx]).sum(-1) - b_logp[idx]).exp()
                a = b_adv[idx]
                a = (a - a.mean()) / (a.std() + 1e-8)
                pg_loss = torch.max(-a * ratio, -a * ratio.clamp(1 - args.clip_coef, 1 + args.clip_coef)).mean()
                v_loss = 0.5 * ((agent.value(b_obs[idx]) - b_ret[idx]) ** 2).mean()
                entropy = d.entropy().sum(-1).mean()
                loss = pg_loss - args.ent_coef * entropy + args.vf_coef * v_loss
                optimizer.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(agent.parameters(), args.max_grad_norm)
                optimizer.step()
                clip_fracs.append(float(((ratio - 1.0).abs() > args.clip_coef).float().mean()))
        rows.append({"iteration": it, "timesteps": steps, "episodes": len(returns),
                     "mean_return": float(np.mean(returns)) if returns else "",
                     "mean_distance_m": float(np.mean(distances)) if distances else "",
                     "policy_loss": float(pg_loss.detach()), "value_loss": float(v_loss.detach()),
                     "clip_fraction": float(np.mean(clip_fracs)) if clip_fracs else 0.0,
                     "steps_per_s": steps / (time.perf_counter() - t0)})
        if returns:
            print(f"{PROG}: {steps:>9,} steps  return {rows[-1]['mean_return']:8.1f}  "
                  f"distance {rows[-1]['mean_distance_m']:6.1f} m  ({rows[-1]['steps_per_s']:,.0f} steps/s)",
                  file=log)
    wall = time.perf_counter() - t0
    rms = _obs_rms(envs)
    envs.close()
    torch.save({"state_dict": agent.state_dict(), "obs_mean": torch.as_tensor(rms.mean),
                "obs_var": torch.as_tensor(rms.var), "n_obs": n_obs, "n_act": n_act, "hidden": args.hidden,
                "bounded_mean": args.bounded_mean}, out / AGENT_FILE)
    with open(out / PROGRESS_FILE, "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    meta = {"algo": CLEANRL_ALGO, "args": asdict(args), "timesteps": steps, "wall_s": wall, "steps_per_s": steps / wall,
            "torch": torch.__version__}
    with open(out / META_FILE, "w", encoding="utf-8") as fh:
        json.dump(meta, fh, indent=2, sort_keys=True)
    return meta


class CleanRLPolicy:
    """A trained ``agent.pt`` as an :mod:`agents.evaluate` policy: the deterministic (mean) action."""

    def __init__(self, folder: str | Path, name: str | None = None) -> None:
        self.name = name or str(folder)
        path = Path(folder) / AGENT_FILE
        if not path.is_file():
            raise AgentError(f"policy {str(folder)!r}: missing {AGENT_FILE} (written by agents.ppo_cleanrl)")
        try:
            data = torch.load(path, map_location="cpu", weights_only=True)
        except Exception as err:
            raise AgentError(f"policy {str(folder)!r}: cannot load {AGENT_FILE} ({err})") from None
        self.n_obs, self.n_act = int(data["n_obs"]), int(data["n_act"])
        self.agent = Agent(self.n_obs, self.n_act, int(data["hidden"]), bounded_mean=bool(data["bounded_mean"]))
        self.agent.load_state_dict(data["state_dict"])
        self.agent.eval()
        self.mean = data["obs_mean"].numpy()
        self.std = np.sqrt(data["obs_var"].numpy() + 1e-8)

    def reset(self, seed: int | None = None) -> None:
        """Nothing to reset: a feed-forward network."""

    def act(self, obs: npt.ArrayLike, info: Mapping[str, Any]) -> npt.NDArray[np.float32]:
        o = (np.asarray(obs, dtype=np.float64) - self.mean) / self.std
        with torch.no_grad():
            mean = self.agent.actor_mean(torch.as_tensor(o, dtype=torch.float32)[None])[0]
        return np.clip(mean.numpy(), -1.0, 1.0).astype(np.float32)


def _parser() -> argparse.ArgumentParser:
    p = CliParser(prog=f"python -m agents.{PROG}", description="Single-file PPO (CleanRL style) on a SoftSoil env.")
    defaults = Args()
    for name, value in asdict(defaults).items():
        flag = "--" + name.replace("_", "-")
        if name == "env_kwargs":
            p.add_argument(flag, nargs="*", default=None, metavar="KEY=VALUE",
                           help=f"env keyword arguments (default {value})")
        elif isinstance(value, bool):
            p.add_argument(flag, action=argparse.BooleanOptionalAction, default=value)
        else:
            p.add_argument(flag, type=type(value), default=value, help=f"default {value}")
    p.add_argument("--out", type=Path, required=True, help="output folder (created)")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point; returns the exit code (0 done, 2 bad input)."""
    try:
        ns = vars(_parser().parse_args(argv))
        out = ns.pop("out")
        kw = ns.pop("env_kwargs")
        args = Args(**ns)
        if kw is not None:
            args.env_kwargs = parse_key_values(kw, "--env-kwargs")
        meta = train(args, out)
    except AgentError as err:
        return cli_error(PROG, str(err))
    except SystemExit as ex:  # --help
        return int(ex.code) if isinstance(ex.code, int) else 0
    print(f"{PROG}: {meta['timesteps']:,} steps in {meta['wall_s']:.1f} s; wrote {out}/{AGENT_FILE}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
