"""Are two trained models the same bit for bit? ``python -m agents.evaluation.compare_runs A B``.

``A`` and ``B`` are trained-model directories (``model.zip`` and, when normalised,
``vecnormalize.pkl``): a shipped policy, a run directory (its final model), a run's
``eval/best`` (what is shipped), ``pretrained/`` or a checkpoint; a folder without
``model.zip`` whose ``eval/best`` has one stands for that. Compared: every tensor of the policy's
``state_dict`` (``policy.pth`` in ``model.zip``: weights, biases, ``log_std``) and the
VecNormalize statistics (observation and return running mean, variance and count, and the
clip and epsilon settings). Each difference is printed with the largest absolute
difference; the exit status is 0 when everything is identical, 1 when something differs
and 2 on bad input. This is the check that training the shipped generalist from its
config reproduces it (docs/benchmark.md).
"""

from __future__ import annotations

import io
import sys
import zipfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from agents.common import MODEL_FILE, AgentError, has_statistics
from agents.policy_files import read_statistics
from softsoil_env.cli import ToolParser


def model_dir(path: str | Path) -> Path:
    """The trained-model directory of ``path``: itself when it holds ``model.zip`` (a run directory: its
    final model), else its ``eval/best``.

    Raises:
        AgentError: neither holds ``model.zip`` (the path named).
    """
    p = Path(path)
    for d in (p, p / "eval" / "best"):
        if (d / MODEL_FILE).is_file():
            return d
    raise AgentError(f"{str(path)!r}: expected a trained-model directory ({MODEL_FILE}) or a run directory "
                     f"with eval/best/{MODEL_FILE}")


def _weights(folder: Path) -> dict[str, np.ndarray]:
    import torch

    with zipfile.ZipFile(folder / MODEL_FILE) as z:
        state = torch.load(io.BytesIO(z.read("policy.pth")), map_location="cpu", weights_only=True)
    return {f"policy.{k}": v.detach().cpu().numpy() for k, v in state.items()}


def _normalisation(folder: Path) -> dict[str, np.ndarray]:
    if not has_statistics(folder):
        return {}
    vn: Any = read_statistics(folder)
    out: dict[str, np.ndarray] = {}
    for name in ("obs_rms", "ret_rms"):
        rms = getattr(vn, name, None)
        if rms is not None:
            for field in ("mean", "var", "count"):
                out[f"vecnormalize.{name}.{field}"] = np.asarray(getattr(rms, field))
    for field in ("clip_obs", "clip_reward", "gamma", "epsilon", "norm_obs", "norm_reward"):
        out[f"vecnormalize.{field}"] = np.asarray(getattr(vn, field))
    return out


def differences(a: str | Path, b: str | Path) -> list[str]:
    """One line per array that is not identical (shape, dtype or any bit) in ``a`` and ``b``; empty when equal."""
    da, db = model_dir(a), model_dir(b)
    left = {**_weights(da), **_normalisation(da)}
    right = {**_weights(db), **_normalisation(db)}
    out = [f"{k}: only in {da if k in left else db}" for k in sorted(set(left) ^ set(right))]
    for k in sorted(set(left) & set(right)):
        x, y = left[k], right[k]
        if x.shape != y.shape or x.dtype != y.dtype:
            out.append(f"{k}: shape/dtype {x.shape} {x.dtype} against {y.shape} {y.dtype}")
        elif x.tobytes() != y.tobytes():
            gap = np.max(np.abs(x.astype(np.float64) - y.astype(np.float64))) if x.size else 0.0
            out.append(f"{k}: differs, largest absolute difference {gap:.3g}")
    return out


def main(argv: Sequence[str] | None = None) -> int:
    parser = ToolParser(prog="compare_runs", description=__doc__.splitlines()[0])
    parser.add_argument("a", help="trained-model or run directory")
    parser.add_argument("b", help="trained-model or run directory")
    args = parser.parse_args(argv)
    try:
        diffs = differences(args.a, args.b)
    except AgentError as e:
        print(f"compare_runs: error: {e}", file=sys.stderr)
        return 2
    n = len(_weights(model_dir(args.a))) + len(_normalisation(model_dir(args.a)))
    if diffs:
        print("\n".join(diffs))
        print(f"{len(diffs)} of {n} arrays differ")
        return 1
    print(f"identical: {n} arrays (policy weights and VecNormalize statistics), bit for bit")
    return 0


if __name__ == "__main__":
    sys.exit(main())
