"""softsoil_env: traction control of an 8x8 wheeled vehicle on soft soil.

Importing the package registers the Gymnasium ids (see :data:`ENV_IDS`), all ``-v1``; the ``-v0``
names of the earlier release are refused with what changed (:mod:`softsoil_env.envs.retired`).
"""

from __future__ import annotations

from typing import Any

from gymnasium.envs.registration import register, registry

__version__ = "0.1.0"

ENV_IDS: dict[str, dict[str, Any]] = {
    "SoftSoil/LAV8x8-v1": {},
    "SoftSoil/LAV8x8-DrySand-v1": {"terrain": "dry_sand"},
    "SoftSoil/LAV8x8-LeanClay-v1": {"terrain": "lean_clay"},
    "SoftSoil/LAV8x8-Mixed-v1": {"mixed_terrains": ("dry_sand", "lean_clay", "sandy_loam", "clayey_soil")},
    # The mixed course for evaluation: one layout of the four soils (drawn from layout_seed 2026,
    # listed in info), the same in every episode; the soils scattered per episode.
    "SoftSoil/LAV8x8-MixedEval-v1": {"mixed_terrains": ("dry_sand", "lean_clay", "sandy_loam", "clayey_soil"),
                                     "layout_seed": 2026},
    # A hill start on dry sand: the vehicle starts at rest 20 m up a grade of 6-10 deg (drawn per
    # reset) and must reach the crest 60 m ahead (reached_goal) before it digs itself in.
    "SoftSoil/LAV8x8-SandSlope-v1": {"terrain": "dry_sand", "slope_deg": (6.0, 10.0), "run_up": -20.0,
                                     "slope_length": 80.0, "time_limit": 60.0, "stuck_min_time": 10.0},
    # A towed sled on dry sand (20 kN of sliding friction plus 1 kN per m/s): cover 200 m under load.
    "SoftSoil/LAV8x8-Tow-v1": {"terrain": "dry_sand", "tow_force_kn": 20.0, "tow_rate_kn_s_per_m": 1.0,
                               "course_length": 200.0, "time_limit": 60.0, "stuck_min_time": 10.0},
    # For policies that generalise: every soil parameter, the weight, the grade of the whole course and
    # a layout of 1-4 soils drawn per episode from configs/randomisation/default.yaml.
    "SoftSoil/LAV8x8-Randomised-v1": {"randomisation": "default"},
}
SINGLE_WHEEL_ID = "SoftSoil/SingleWheel-v1"


#: The entry point of the retired ids, single and vector (it raises, naming the successor and the changes).
RETIRED_ENTRY_POINT = "softsoil_env.envs.retired:retired"
#: Each retired id and the id that replaces it (:mod:`softsoil_env.envs.retired` refuses the first).
RETIRED_IDS: dict[str, str] = {env_id.removesuffix("-v1") + "-v0": env_id for env_id in (*ENV_IDS, SINGLE_WHEEL_ID)}


def _register() -> None:
    # No step limit (max_episode_steps=None): every env truncates itself at its own
    # ``time_limit`` [s] of simulated time, whatever its ``control_hz``.
    for env_id, kwargs in ENV_IDS.items():
        if env_id not in registry:
            register(id=env_id, entry_point="softsoil_env.envs.env:SoftSoilEnv", kwargs=dict(kwargs),
                     max_episode_steps=None, vector_entry_point="softsoil_env.envs.vector_env:SoftSoilVectorEnv")
    if SINGLE_WHEEL_ID not in registry:
        register(id=SINGLE_WHEEL_ID, entry_point="softsoil_env.envs.single_wheel_env:SingleWheelEnv",
                 max_episode_steps=None)
    for old_id, new_id in RETIRED_IDS.items():
        if old_id not in registry:
            register(id=old_id, entry_point=RETIRED_ENTRY_POINT, kwargs={"old_id": old_id, "new_id": new_id},
                     max_episode_steps=None, vector_entry_point=RETIRED_ENTRY_POINT, disable_env_checker=True)


_register()

__all__ = ["ENV_IDS", "RETIRED_IDS", "SINGLE_WHEEL_ID", "__version__"]
