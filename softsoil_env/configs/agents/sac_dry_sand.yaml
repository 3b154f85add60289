# SAC on dry sand (the paper's Table 2 soil, 28 klb, 1000 m course, 40 s episodes).
#
#   python -m agents.training.train --config configs/agents/sac_dry_sand.yaml --out runs/sac_dry_sand
#
# rl-zoo3 layout (the top-level key is the env id, its env kwargs under `env_kwargs`, where rl-zoo3
# reads them; rl-zoo3 ignores the `softsoil:` block):
#
#   python -m rl_zoo3.train --algo sac --env SoftSoil/LAV8x8-DrySand-v1 --gym-packages softsoil_env \
#       -conf configs/agents/sac_dry_sand.yaml --seed 4
#
# Starting point: rl-zoo3's SAC settings for continuous control (Pendulum/BipedalWalker family).
# Slower per env step than PPO on a CPU (a gradient step per transition).
SoftSoil/LAV8x8-DrySand-v1:
  n_envs: 4
  n_timesteps: !!float 3e5
  policy: 'MlpPolicy'
  normalize: true            # VecNormalize on observations and rewards (SB3 stores raw transitions
                             # and normalises each sampled batch with the current statistics)
  learning_rate: !!float 7.3e-4
  buffer_size: 300000
  batch_size: 256
  learning_starts: 10000
  gamma: 0.99
  tau: 0.02
  train_freq: 8              # steps per env between updates (32 transitions over 4 envs)
  gradient_steps: 8
  ent_coef: 'auto'
  policy_kwargs: "dict(log_std_init=-3, net_arch=[256, 256])"
  env_kwargs:
    course_length: 1000.0    # [m] the fastest vehicle covers ~960 m in 40 s: distance in 40 s never saturates
    stuck_min_time: 10.0     # [s] the paper's profile barely moves the vehicle before 9 s: judge immobilised after 10 s
    slip_weight: 10.0        # 10x the env's default: at weight 1 a full-torque launch (about 1 s with a wheel
                             # above 20 % slip) pays for itself in distance, so PPO learned to spin the wheels

# Our settings (agents.training.train); rl-zoo3 ignores this block.
softsoil:
  algo: sac
  seed: 4                    # training envs 4..7, evaluation env 1004; agents.evaluation.evaluate uses 10000 on
  eval_freq: 20000           # env steps over all envs
  eval_episodes: 5
  checkpoint_freq: 50000     # env steps over all envs
