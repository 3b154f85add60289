# PPO on dry sand (the paper's Table 2 soil, 28 klb, 1000 m course, 40 s episodes).
#
#   python -m agents.train --config configs/agents/ppo_dry_sand.yaml --out agents/policies/ppo_dry_sand
#
# Hyperparameters in the rl-zoo3 layout: the top-level key is the env id, and the same file
# works with rl-zoo3 (which ignores the `softsoil:` block):
#
#   python -m rl_zoo3.train --algo ppo --env SoftSoil/LAV8x8-DrySand-v0 --gym-packages softsoil_env \
#       -conf configs/agents/ppo_dry_sand.yaml --seed 1 --env-kwargs slip_weight:10.0
#
# Starting point: rl-zoo3's continuous-control PPO settings (BipedalWalker/MuJoCo family),
# with fewer steps per env per update because an episode is only 800 steps.
SoftSoil/LAV8x8-DrySand-v0:
  n_envs: 8
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  normalize: true            # VecNormalize on observations and rewards (gamma below)
  n_steps: 256               # per env: 2048 transitions per update
  batch_size: 256
  n_epochs: 10
  gamma: 0.99                # horizon ~100 steps = 5 s of driving
  gae_lambda: 0.95
  learning_rate: lin_3e-4    # rl-zoo3 schedule: linear from 3e-4 to 0
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-1.0, ortho_init=False, activation_fn=nn.Tanh, net_arch=dict(pi=[64, 64], vf=[64, 64]))"

# Our settings (agents.train); rl-zoo3 ignores this block.
softsoil:
  algo: ppo
  seed: 1                    # training envs 1..8, evaluation env 1001; agents.evaluate uses 10000 on
  eval_freq: 20000           # env steps over all envs
  eval_episodes: 5
  checkpoint_freq: 100000    # env steps over all envs
  env_kwargs:
    course_length: 1000.0    # [m] the fastest vehicle covers ~960 m in 40 s: distance in 40 s never saturates
    stuck_min_time: 10.0     # [s] the paper's profile barely moves the vehicle before 9 s: judge immobilised after 10 s
    slip_weight: 10.0        # 10x the env's default: at weight 1 a full-torque launch (about 1 s with a wheel
                             # above 20 % slip) pays for itself in distance, so PPO learned to spin the wheels
