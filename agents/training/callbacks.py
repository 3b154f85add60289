"""The stable-baselines3 callbacks of :mod:`agents.training.train`: a progress bar, the best policy
directory, the stop on SIGINT/SIGTERM, checkpoints and an evaluation callback that writes atomically
(imported only when a training starts: this module needs stable-baselines3)."""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from stable_baselines3.common.callbacks import BaseCallback, EvalCallback

from ..common import GracefulStop

PROG = "train"

class TqdmProgress(BaseCallback):
    """A plain tqdm progress bar over env steps (SB3's own bar needs rich)."""

    def __init__(self, total: int, initial: int = 0) -> None:
        super().__init__()
        self.total = total
        self.initial = initial
        self.bar: Any = None

    def _on_training_start(self) -> None:
        from tqdm import tqdm

        self.bar = tqdm(total=self.total, initial=self.initial, desc=PROG, unit="step", file=sys.stderr,
                        dynamic_ncols=True)

    def _on_step(self) -> bool:
        if self.bar is not None:
            self.bar.update(self.training_env.num_envs)
        return True

    def _on_training_end(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None

class SavePolicyDir(BaseCallback):
    """Write a loadable policy directory (model, statistics, meta); called on each new best evaluation."""

    def __init__(self, folder: Path, meta: dict[str, Any], save: Callable[..., Any]) -> None:
        super().__init__()
        self.folder = folder
        self.meta = meta
        self.save = save

    def _on_step(self) -> bool:
        self.save(self.model, self.folder, {**self.meta, "timesteps": int(self.num_timesteps),
                                                  "interrupted": False,
                                                  "best_mean_reward": float(getattr(self.parent,
                                                                                    "best_mean_reward", 0.0))})
        return True

class StopOnSignal(BaseCallback):
    """Ends ``learn`` at the step after a stop signal (:class:`agents.common.GracefulStop`); says when it starts."""

    def __init__(self, stop: GracefulStop, log: Any) -> None:
        super().__init__()
        self.stop = stop
        self.log = log

    def _on_training_start(self) -> None:
        print(f"{PROG}: training from step {self.model.num_timesteps} (pid {os.getpid()}; SIGINT or SIGTERM "
              "stops it and saves)", file=self.log, flush=True)

    def _on_step(self) -> bool:
        return not self.stop.requested

class Checkpoints(BaseCallback):
    """Every ``every`` calls (``checkpoint_freq`` env steps over the envs), a policy directory
    ``checkpoints/model_<steps>_steps/`` (model, statistics, meta, resume state), written whole."""

    def __init__(self, folder: Path, every: int, meta: dict[str, Any], wall: Callable[[], float],
                 save: Callable[..., Any]) -> None:
        super().__init__()
        self.folder = folder
        self.every = every
        self.meta = meta
        self.wall = wall
        self.save = save

    def _on_step(self) -> bool:
        if self.n_calls % self.every == 0:
            steps = int(self.num_timesteps)
            self.save(self.model, self.folder / f"model_{steps}_steps",
                            {**self.meta, "timesteps": steps, "interrupted": False, "checkpoint": True,
                             "wall_s": round(self.wall(), 2)})
        return True

class AtomicEval(EvalCallback):
    """SB3's EvalCallback whose ``evaluations.npz`` is written to a temporary file, then renamed."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.final_path: str | None = None
        if self.log_path is not None:
            self.final_path = self.log_path + ".npz"
            self.log_path = os.path.join(os.path.dirname(self.log_path), ".evaluations.tmp")

    def _on_step(self) -> bool:
        go = super()._on_step()
        if self.log_path is not None and self.final_path is not None and os.path.exists(self.log_path + ".npz"):
            os.replace(self.log_path + ".npz", self.final_path)
        return bool(go)
