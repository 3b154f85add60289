"""Policies that need no training: the classical baselines (stepped, constant, slip control,
adaptive slip, the inflation schedule) and the residual policy built on one of them."""
