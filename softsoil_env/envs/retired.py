"""Ids of earlier versions, kept registered so that asking for one says what changed.

Every id of this release is ``-v1`` (:data:`softsoil_env.ENV_IDS`). The ``-v0`` names stay in
Gymnasium's registry with this module's entry points, which raise :class:`RetiredEnvError`
naming the new id and the changes (:data:`V1_CHANGES`), for ``gym.make`` and ``gym.make_vec``
alike: a script written for ``-v0`` stops with the reason instead of running a different env
under the old name (Gymnasium's convention: behaviour or spaces that change get a new version).
"""

from __future__ import annotations

from typing import Any, NoReturn

import gymnasium as gym

#: What changed from ``-v0`` to ``-v1``, for the message (CHANGELOG.md has the details).
V1_CHANGES = (
    "the torque actions drive only by default (torque_range=(0, 1): actions -1..1 ask for 0..full torque, a "
    "random network's zero action for half torque; -v0 mapped them onto -1..1, braking included: pass "
    "torque_range=(-1, 1) to brake), so that plain PPO from scratch learns to drive; and every id runs this "
    "release's soil-tire model, so trajectories differ from -v0's"
)


class RetiredEnvError(gym.error.Error):
    """An id of an earlier version was asked for: the message names its successor and the changes."""


def retired(old_id: str, new_id: str, **_: Any) -> NoReturn:
    """The entry point (single and vector) of a retired id: refuse it with the reason."""
    raise RetiredEnvError(f"{old_id} is retired: use {new_id}. In -v1 {V1_CHANGES}.")
