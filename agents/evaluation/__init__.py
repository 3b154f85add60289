"""Evaluation: episode metrics, policies side by side, the task table, the benchmark
(every policy on every task), rl-zoo3 runs beside the baselines and bit-for-bit run comparison."""
