"""Helpers shared by the model's test files: the shipped tire and terrains and the two model settings
(``test_soil_tire``, ``test_soil_tire_extensions``); a settled 8x8 vehicle on a uniform course and the
time steps it runs at (``test_simulation``, ``test_vehicle``, ``test_terrain``, ``test_contact``,
``test_backend``); the bit-for-bit comparison of env outputs (``same_bits``)."""

from __future__ import annotations

import subprocess
import time
from collections.abc import Callable
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from softsoil_env import config
from softsoil_env.params import ModelParams, SimulationParams
from softsoil_env.physics import terrain
from softsoil_env.physics.simulation import Simulation

PHYSICS_DT = 0.005
CONTROL_DT = 0.05
SUBSTEPS_PER_S = round(1.0 / PHYSICS_DT)
STEPS_PER_S = round(1.0 / CONTROL_DT)

TIRE = config.load_tire()
R_TIRE = TIRE.radius
TERRAIN_NAMES = config.list_presets("terrains")
TERRAINS = {name: config.load_terrain(name) for name in TERRAIN_NAMES}
PAPER = ModelParams.paper()
FULL = ModelParams()


@cache
def course(name: str) -> terrain.Course:
    """A 300 m course of one terrain (read-only; each Simulation has its own soil memory)."""
    return terrain.Course.uniform(config.load_terrain(name), length=300)


def make_sim(terrain_name: str, gvw_klb: float = 28, settle_time: float = 3.0, grade: float = 0.0,
             model: ModelParams | None = None) -> Simulation:
    """A settled LAV-25-class vehicle at rest on a uniform course (the full model by default)."""
    params = SimulationParams(physics_dt=PHYSICS_DT, control_dt=CONTROL_DT, settle_time=settle_time, grade=grade,
                              model=model or ModelParams())
    return Simulation(config.load_vehicle(gvw_klb=gvw_klb), course(terrain_name), params)


def wait_for(what: str, ok: Callable[[], bool], proc: subprocess.Popen[bytes], log: Path, timeout: float) -> None:
    """Wait until ``ok()`` while the subprocess ``proc`` runs; an AssertionError (with its ``log``) if it
    exits first or ``timeout`` [s] passes (then it is killed)."""
    deadline = time.monotonic() + timeout
    while not ok():
        if proc.poll() is not None:
            raise AssertionError(f"the run exited ({proc.returncode}) before {what}:\n{log.read_text()}")
        if time.monotonic() > deadline:
            proc.kill()
            raise AssertionError(f"no {what} within {timeout} s:\n{log.read_text()}")
        time.sleep(0.2)


REPO = Path(__file__).resolve().parents[1]


def signal_run(module: str, argv: list[str], log: Path, what: str, ok: Callable[[], bool], signum: int,
               timeout: float = 180.0, stdout: bool = True, repeat: int = 1) -> int:
    """Run ``python -m module *argv`` from the repository root, its stderr (and, with ``stdout``, its stdout)
    in ``log``; send it ``signum`` (``repeat`` times, 0.01 s apart) once ``ok()`` (:func:`wait_for`, within
    ``timeout`` [s]) and return its exit code. It is killed if it outlives the test."""
    import sys

    with open(log, "wb") as fh:
        proc = subprocess.Popen([sys.executable, "-m", module, *argv], cwd=REPO,
                                stdout=fh if stdout else subprocess.DEVNULL, stderr=fh)
        try:
            wait_for(what, ok, proc, log, timeout)
            for k in range(repeat):
                if k:
                    time.sleep(0.01)
                proc.send_signal(signum)
            return proc.wait(timeout=120)
        finally:
            if proc.poll() is None:
                proc.kill()


def assert_batch_replays_single(env_id: str, kwargs: dict[str, Any], actions: np.ndarray, seed: int) -> None:
    """Sub-env i of ``make_vec(env_id, num_envs=n, **kwargs)`` reset with ``seed`` replays ``gym.make``'s env
    reset with ``seed + i``, observation for observation, bit for bit, over ``actions`` (steps, n, k)
    until the single env's episode ends."""
    import gymnasium as gym

    n = actions.shape[1]
    venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
    rows = [venv.reset(seed=seed)[0]]
    rows += [venv.step(a)[0] for a in actions]
    for i in range(n):
        env = gym.make(env_id, **kwargs)
        obs, _ = env.reset(seed=seed + i)
        assert np.array_equal(obs, rows[0][i])
        for t, a in enumerate(actions):
            obs, _, term, trunc, _ = env.step(a[i])
            if term or trunc:
                break
            assert np.array_equal(obs, rows[t + 1][i])



TOOLS_ONLY = ("matplotlib", "tqdm", "torch", "stable_baselines3", "tensorboard", "rich", "pygame", "moviepy", "ray")
"""Packages of the extras: ``softsoil_env`` (making and stepping an env) must not need them."""


def import_blocker(blocked: tuple[str, ...]) -> str:
    """Python source that makes importing any of ``blocked`` (top-level names) fail in the interpreter that
    runs it: the first lines of a ``python -c`` script that must do without them."""
    return f"""
import importlib.abc, sys
BLOCKED = {blocked!r}
class Blocker(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.partition(".")[0] in BLOCKED:
            raise ImportError(f"blocked: {{name}}")
        return None
sys.meta_path.insert(0, Blocker())
"""


def same_bits(a: object, b: object) -> bool:
    """Equal, bit for bit, through dicts, lists, tuples and (object) arrays."""
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(same_bits(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return isinstance(b, (list, tuple)) and len(a) == len(b) and all(same_bits(x, y) for x, y in zip(a, b))
    if isinstance(a, np.ndarray) and a.dtype == object:
        return isinstance(b, np.ndarray) and a.shape == b.shape and all(
            same_bits(x, y) for x, y in zip(a.ravel(), b.ravel()))
    if isinstance(a, (np.ndarray, float, int, np.number, bool, np.bool_)):
        x, y = np.ascontiguousarray(a), np.ascontiguousarray(b)
        return x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes()
    return a == b
