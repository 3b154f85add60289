# The smallest sweep: 2 trials (seeds 1 and 2) of plain PPO on dry sand, 2048 env steps each.
# It runs in the default test suite (tests/test_sweep.py).
#
#   python -m agents.training.sweep --config configs/sweeps/tiny.yaml --out runs/sweep_tiny
train_config: ppo_dry_sand          # configs/agents/ppo_dry_sand.yaml: every trial starts from it
set:                                # the same in every trial
  n_timesteps: 2048
  n_envs: 2
  n_steps: 128                      # per env: 256 transitions per update, 8 updates
  batch_size: 128
  n_epochs: 2
  learning_rate: 3.0e-4
  softsoil.pretrain: null           # no behaviour cloning: plain PPO from scratch
  softsoil.eval_freq: 512           # env steps over the envs: 4 evaluations
  softsoil.eval_episodes: 1
  softsoil.checkpoint_freq: 512     # a stopped trial continues from its latest checkpoint
grid:                               # every combination is a trial
  seed: [1, 2]
resources:
  cpus_per_trial: 1
