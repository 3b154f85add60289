# PPO on dry sand, stage 2 of 2: from the stage-1 policy (ppo_dry_sand_base.yaml), 1 M steps
# more, penalising the time in excess slip with a margin.
#
#   python -m agents.train --config configs/agents/ppo_dry_sand.yaml --out agents/policies/ppo_dry_sand
#
# (from the repository root: init_from is a path). Hyperparameters in the rl-zoo3 layout;
# rl-zoo3 itself has no warm start, so this stage is agents.train's alone.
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
  ent_coef: 0.001            # keeps the restarted exploration from collapsing at once
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-1.0, ortho_init=False, activation_fn=nn.Tanh, net_arch=dict(pi=[64, 64], vf=[64, 64]))"

# Our settings (agents.train); rl-zoo3 ignores this block.
softsoil:
  algo: ppo
  seed: 11                   # training envs 11..18, evaluation env 1011; agents.evaluate uses 10000 on
  eval_freq: 20000           # env steps over all envs
  eval_episodes: 5
  checkpoint_freq: 100000    # env steps over all envs
  init_log_std: -0.7         # restart exploration: the stage-1 policy's is -1.85 (sigma 0.16) and its mean
                             # torque on two wheels sits beyond the action limit, where clipped samples give
                             # PPO no gradient back below it; sigma 0.5 reaches there
  init_from: agents/policies/ppo_dry_sand_base   # start from this policy (its weights and normalisation)
  env_kwargs:
    course_length: 1000.0    # [m] the fastest vehicle covers ~960 m in 40 s: distance in 40 s never saturates
    stuck_min_time: 10.0     # [s] the paper's profile barely moves the vehicle before 9 s: judge immobilised after 10 s
    slip_penalty: any        # 1 per step with any wheel's |slip| above the threshold: the time in excess slip
                             # itself. With the default (the mean over wheels of the excess) at weight 10,
                             # stage 1 drove the front-right wheel, on virgin soil, at full torque and 20-22 %
                             # slip for about 0.3 s an episode while accelerating (0.7 s after 0.5 M steps more
                             # at weight 10 and 0.3 s at weight 40, both with the 15 % margin below). From
                             # scratch with this penalty PPO had not yet moved after 0.24 M steps: exploring
                             # torques spin wheels, so standing still pays; hence the warm start
    slip_weight: 1.0         # per step in excess: 20 per second, against about 17 m of progress per second
    slip_threshold: 0.15     # [-] a margin below the 20 % that the evaluation counts as excess
