"""The parts of ``mpc-real-loop`` one at a time, as ``wmr bench --agent NAME=benchmarks/real_loop_ablation.py:FACTORY``
factories (docs/mpc.md, "The MPC on a real loop"): each is ``make_agent("mpc-real-loop", env=env)`` with some of its
switches off, rebuilt for each condition's env by its ``for_env`` as the registered agent is.

- ``lag_model``: the actuator lag in the MPC's model only (no delay compensation, no estimator);
- ``estimator``: the extended Kalman filter only;
- ``delay_lag``: delay compensation and the lag model, no estimator;
- ``effort_1e_4``: all three parts at the effort weight lam = 1e-4 (the default, the MPC's: 3e-6);
- ``lag_share_half``: all three parts, the lag model's tau half the nominal one.

``mpc`` is none of them and ``mpc-predicted`` the delay compensation (with the predictor's lag inversion), both registered.
"""

from __future__ import annotations

from typing import Any

from wmr_baselines import make_agent


def lag_model(env: Any) -> Any:
    """``mpc-real-loop`` with the lag model alone."""
    return make_agent("mpc-real-loop", env=env, delay=False, estimator=False)


def estimator(env: Any) -> Any:
    """``mpc-real-loop`` with the estimator alone."""
    return make_agent("mpc-real-loop", env=env, delay=False, lag=False)


def delay_lag(env: Any) -> Any:
    """``mpc-real-loop`` with delay compensation and the lag model, without the estimator."""
    return make_agent("mpc-real-loop", env=env, estimator=False)


def effort_1e_4(env: Any) -> Any:
    """``mpc-real-loop`` at the effort weight lam = 1e-4."""
    return make_agent("mpc-real-loop", env=env, lam=1e-4)


def lag_share_half(env: Any) -> Any:
    """``mpc-real-loop`` whose lag model has half the nominal tau (the random scenario's mean draw)."""
    return make_agent("mpc-real-loop", env=env, lag_share=0.5)
