"""The MPC yardstick (wmr_baselines.mpc): tracking without disturbance, wheel limits, the effort weight's trade-off,
the oracle against the realistic MPC, and the fallback of a failed solve."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

import wmr_gym  # noqa: F401  (registers the env)
from wmr_baselines import make_agent
from wmr_baselines.mpc import GEOMETRY, MPC, MPCOracle, extrapolated_reference
from wmr_bench.tuning import rollout
from wmr_gym.dynamics import body_to_wheels
from wmr_gym.observation import Obs


def run(agent, n, seed, steps, **env_kwargs):
    """Commands, infos and the env of ``agent`` over ``steps`` periods of ``n`` robots (privileged preview when asked)."""
    env = gymnasium.make_vec("WMRSlip-v0", num_envs=n, vectorization_mode="vector_entry_point", max_episode_steps=steps, **env_kwargs)
    obs, info = env.reset(seed=seed)
    state, commands, errors = None, [], []
    for _ in range(steps):
        extra = {"preview": env.unwrapped.privileged_preview(agent.preview_times)} if agent.privileged else {}
        action, state = agent.predict(obs, state, **extra)
        commands.append(action)
        obs, _, _, _, info = env.step(action)
        errors.append(info["position_error"])
    return np.array(commands), np.array(errors)


def test_without_disturbance_from_the_reference_the_error_stays_below_a_tenth_of_a_millimetre_second():
    iae = rollout(MPC(), num_envs=1, scenario="nominal").iae()
    assert iae[0] < 1e-4, iae


def test_commands_are_finite_and_inside_the_wheel_limits_through_v_zero_and_from_standing_starts():
    agent = MPC()
    commands, _ = run(agent, 2, 3, 120, standing_start_probability=1.0)
    assert np.isfinite(commands).all()
    paper, _ = run(MPC(), 1, 0, 250, scenario="paper")  # the paper's wind pushes the commanded v through 0 (FSMC's too)
    speeds = np.concatenate(([1.0], paper[:, 0, 0]))  # the paper's start: applied v = 1 m/s
    assert np.isfinite(paper).all() and (np.diff(np.sign(speeds)) != 0).any()
    for batch in (commands, paper):
        right, left = body_to_wheels(GEOMETRY, batch[..., 0].astype(float), batch[..., 1].astype(float))
        assert np.abs(right).max() <= GEOMETRY.wheel_speed_limit * (1 + 1e-6)
        assert np.abs(left).max() <= GEOMETRY.wheel_speed_limit * (1 + 1e-6)


def test_the_compiled_problem_solves_as_casadis_own_evaluation_of_it():
    """The C that CasADi generates and gcc compiles (the default) against CasADi's SX virtual machine on the same
    problem: the same commands over 150 periods of 2 disturbed robots (IPOPT's path differs by round-off only)."""
    compiled, _ = run(MPC(), 2, 1000, 150)
    interpreted, _ = run(MPC(compiled=False), 2, 1000, 150)
    np.testing.assert_allclose(compiled, interpreted, rtol=0, atol=1e-6)
    with pytest.raises(ValueError, match="compiled"):
        MPC(compiled=1)


def test_compiling_the_problem_touches_nothing_in_the_working_folder(tmp_path, monkeypatch):
    """The generated C goes straight into the compiler's own temporary folder: a user's file of the same name in the
    working folder is left as it was, and two processes compiling in one folder (``wmr tune``'s workers) cannot take
    each other's file."""
    from wmr_baselines.mpc import compiled_problem

    monkeypatch.chdir(tmp_path)
    (tmp_path / "mpc_nlp.c").write_text("a user's file\n")
    library = compiled_problem(2)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mpc_nlp.c"]
    assert (tmp_path / "mpc_nlp.c").read_text() == "a user's file\n"
    assert library is None or not library.startswith(str(tmp_path))


def _compile_in_worker(intervals):
    from wmr_baselines.mpc import compilation, compiled_problem

    compilation.cache_clear()  # a library the parent compiled is the parent's: compile this worker's own
    return compiled_problem(intervals)


def test_the_compiled_library_is_removed_when_a_forked_worker_ends():
    """``wmr bench`` runs conditions in forked workers, which multiprocessing ends without atexit: the worker's
    compiled problem is removed at its end all the same."""
    import multiprocessing
    import os
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("fork")) as pool:
        library = pool.submit(_compile_in_worker, 2).result()
        assert library is not None and os.path.exists(library)
    assert not os.path.exists(os.path.dirname(library))


def test_a_larger_effort_weight_gives_less_effort_and_more_error_on_the_same_episodes():
    figures = [rollout(MPC(lam=lam), num_envs=2, seed=100000, max_episode_steps=200) for lam in (1e-7, 1e-5, 1e-3)]
    iae, p_avg = [run.iae().mean() for run in figures], [run.p_avg().mean() for run in figures]
    assert iae == sorted(iae) and p_avg == sorted(p_avg, reverse=True), (iae, p_avg)


def test_the_oracle_is_no_worse_than_the_realistic_mpc_on_the_same_episodes():
    _, realistic = run(MPC(), 3, 100000, 200)
    _, oracle = run(MPCOracle(), 3, 100000, 200)
    iae = lambda errors: np.abs(errors).sum(axis=(0, 2)) * 0.01  # noqa: E731  (rectangle rule: the same for both)
    assert (iae(oracle) <= iae(realistic) * 1.02).all() and iae(oracle).mean() < iae(realistic).mean(), (iae(oracle), iae(realistic))


def test_the_oracle_refuses_to_act_without_its_preview():
    obs = np.zeros((1, len(Obs)))
    obs[:, Obs.COS_HEADING] = 1.0
    with pytest.raises(ValueError, match="privileged"):
        MPCOracle().predict(obs)


class FailingSolver:
    """A solver that raises (as IPOPT's interface does on a crash) or returns a NaN plan claimed as a success."""

    def __init__(self, how):
        self.how = how

    def __call__(self, **_):
        if self.how == "raise":
            raise RuntimeError("injected solver failure")
        return {"x": np.full(24, np.nan)}

    def stats(self):
        return {"success": True}


@pytest.mark.parametrize("how", ["raise", "nan"])
def test_an_injected_solver_failure_falls_back_to_the_shifted_plan_and_is_counted(how, monkeypatch):
    agent = MPC()
    env = gymnasium.make_vec("WMRSlip-v0", num_envs=2, vectorization_mode="vector_entry_point")
    obs, _ = env.reset(seed=5)
    action, state = agent.predict(obs)
    obs, *_ = env.step(action)
    _, lbg, ubg = agent.solver()
    monkeypatch.setattr(agent, "solver", lambda cold=False: (FailingSolver(how), lbg, ubg))
    fallback, _ = agent.predict(obs, state)
    assert agent.last_fallbacks.all() and np.isfinite(fallback).all()
    plan = state[:, 3 : 3 + 2 * agent.intervals]  # the shifted previous plan: its first interval's ramp and turn rate
    v0 = obs[:, Obs.APPLIED_SPEED].astype(float)
    expected = np.stack((v0 + (plan[:, 0] - v0) * agent.dt / agent.interval, plan[:, agent.intervals]), axis=1)
    np.testing.assert_allclose(fallback, expected, rtol=1e-5, atol=1e-6)


def test_fallbacks_are_counted_in_the_episode_rows(monkeypatch):
    from wmr_bench.episodes import Condition, run_condition
    from wmr_bench.ranking import episode_row

    agent = make_agent("mpc")
    _, lbg, ubg = agent.solver()
    monkeypatch.setattr(agent, "solver", lambda cold=False: (FailingSolver("raise"), lbg, ubg))
    rows = [episode_row(e) for e in run_condition({"mpc": agent, "fsmc": make_agent("fsmc")}, Condition("random"), [7], keep_series=0)]
    mpc, fsmc = rows
    assert mpc["fallbacks"] == mpc["steps"] and mpc["solve_time_p99_us"] >= mpc["solve_time_median_us"] > 0
    assert fsmc["fallbacks"] is None and not mpc["privileged"]


def test_the_reference_extrapolation_is_exact_on_a_circle():
    radius, rate, t = 2.0, 0.7, np.array([0.1, 0.3, 0.45])
    obs = np.zeros((1, len(Obs)))
    obs[0, [Obs.REF_VELOCITY_X, Obs.REF_VELOCITY_Y]] = (0.0, radius * rate)  # at (R, 0), turning left
    obs[0, [Obs.REF_ACCELERATION_X, Obs.REF_ACCELERATION_Y]] = (-radius * rate**2, 0.0)
    exact = np.stack((radius * np.cos(rate * t) - radius, radius * np.sin(rate * t)), axis=1)
    np.testing.assert_allclose(extrapolated_reference(obs, t, substeps=64)[0], exact, atol=1e-5)


def test_the_privileged_preview_is_the_reference_and_wind_the_env_then_shows():
    env = gymnasium.make_vec("WMRSlip-v0", num_envs=2, vectorization_mode="vector_entry_point")
    _, info = env.reset(seed=11)
    times = np.array([0.0, 0.05, 0.1])
    preview = env.unwrapped.privileged_preview(times)
    start, winds = info["ref"].copy(), []
    for k in range(10):
        _, _, _, _, info = env.step(np.zeros((2, 2)))
        winds.append(np.stack((info["disturbance"]["p_x"], info["disturbance"]["p_y"]), axis=1))
        if k in (4, 9):
            np.testing.assert_allclose(preview["reference"][:, k // 5], info["ref"] - start, atol=1e-12)
    np.testing.assert_allclose(preview["wind"][:, 1], np.mean(winds[5:], axis=0), atol=0.02)  # samples' mean vs the exact mean
    with pytest.raises(ValueError, match="times"):
        env.unwrapped.privileged_preview([0.1, 0.2])


@pytest.mark.parametrize("magnitude", [1e-300, 1e10, 1e300])
def test_extreme_finite_observations_give_finite_commands(magnitude):
    """A problem IPOPT cannot solve (parameters at 1e300) falls back, still a finite command inside the wheel limits."""
    rng = np.random.default_rng(0)
    obs = magnitude * rng.choice((-1.0, 1.0), (3, len(Obs)))
    obs[:, [Obs.COS_HEADING, Obs.SIN_HEADING, Obs.SIN_HEADING_ERROR, Obs.COS_HEADING_ERROR]] = np.clip(
        obs[:, [Obs.COS_HEADING, Obs.SIN_HEADING, Obs.SIN_HEADING_ERROR, Obs.COS_HEADING_ERROR]], -1.0, 1.0)
    for agent in (MPC(), MPCOracle()):
        extra = {} if not agent.privileged else {"preview": {"k_t": np.zeros(3), "k_s": np.zeros(3), "omega_s": np.zeros(3),
                                                             "wind": np.zeros((3, 12, 2)), "reference": np.zeros((3, 12, 2))}}
        action, state = agent.predict(obs, **extra)
        action, _ = agent.predict(obs, state, **extra)
        assert np.isfinite(action).all()
        right, left = body_to_wheels(GEOMETRY, action[:, 0].astype(float), action[:, 1].astype(float))
        assert max(np.abs(right).max(), np.abs(left).max()) <= GEOMETRY.wheel_speed_limit * (1 + 1e-6)


def test_the_tuners_horizon_range_holds_only_horizons_the_mpc_accepts():
    from wmr_bench.tuning import search_space

    horizon = search_space("mpc")["horizon"]
    assert (horizon.low, horizon.high) == MPC.TUNING_RANGES["horizon"]
    MPC(horizon=horizon.low)  # 12 intervals of exactly one period
    with pytest.raises(ValueError, match="shorter than one control period"):
        MPC(horizon=0.9 * horizon.low)
    assert search_space("mpc")["lam"].low == pytest.approx(3e-7)  # the other gains keep the default / 10 .. x 10 rule


def test_the_compiler_cc_names_is_used_and_a_failing_one_falls_back_to_the_interpreter_saying_why(tmp_path, monkeypatch):
    """``CC`` is honoured (a wrapper script logs its call, then runs gcc); a ``CC`` that is not there, or that exits 0
    but writes garbage, leaves the problem to CasADi's SX virtual machine, and the mode says why."""
    import shutil
    import stat

    from wmr_baselines.mpc import compilation

    def script(name, body):
        path = tmp_path / name
        path.write_text(f"#!/bin/sh\n{body}\n")
        path.chmod(path.stat().st_mode | stat.S_IEXEC)
        return str(path)

    log = tmp_path / "calls.log"
    gcc = shutil.which("gcc") or shutil.which("cc")
    cases = [(script("logging-cc", f'echo "$@" >> {log}\nexec {gcc} "$@"'), "compiled C"),
             (str(tmp_path / "absent-cc"), "is not an executable"),
             (script("garbage-cc", 'for a; do o=$a; done; echo garbage > "$o"; exit 0'), "wrote no loadable library"),
             (script("failing-cc", "echo 'error: no' >&2; exit 3"), "failed with status 3")]  # fmt: skip
    try:
        for compiler, said in cases:
            monkeypatch.setenv("CC", compiler)
            compilation.cache_clear()
            mode = compilation(2)
            assert said in mode.mode and (mode.library is not None) == (said == "compiled C"), (compiler, mode)
            if mode.library is None:
                assert MPC(intervals=2, horizon=0.04).solver_mode == mode.mode
        assert "-shared" in log.read_text()
        monkeypatch.delenv("CC")
        monkeypatch.setenv("PATH", str(tmp_path / "nowhere"))
        compilation.cache_clear()
        assert compilation(2).library is None and "neither gcc nor cc" in compilation(2).mode
    finally:
        compilation.cache_clear()  # later tests compile with the machine's own compiler


def test_a_bench_run_prints_once_and_records_how_the_mpc_solves(tmp_path):
    import io

    from wmr_bench.bench import BenchSettings, run_bench

    printed = io.StringIO()
    results = run_bench(BenchSettings(agents=["mpc", "mpc-tuned"], scenarios=("random",), episodes=1, difficulties=[1.0], plots=False,
                                      out=None, progress=False, workers=1), stream=printed)  # fmt: skip
    solvers = results["settings"]["solvers"]
    assert set(solvers) == {"mpc", "mpc-tuned"} and len(set(solvers.values())) == 1
    assert printed.getvalue().count("IPOPT evaluates the problem by") == 1
    assert f"note: mpc, mpc-tuned: IPOPT evaluates the problem by {solvers['mpc']}" in printed.getvalue()


def test_the_delay_compensated_mpc_is_the_mpc_without_delay_and_tracks_better_with_one():
    """``mpc-predicted`` (the MPC fed the observation predicted over the loop's delay, wmr_baselines.prediction): without
    latency it is the MPC command for command; under a 3-period latency (paper scenario, deterministic) its IAE is a
    fraction of the MPC's, which answers a 30 ms old observation."""
    plain_env = gymnasium.make_vec("WMRSlip-v0", num_envs=2, vectorization_mode="vector_entry_point", scenario="random")
    wrapped, plain = make_agent("mpc-predicted", env=plain_env), make_agent("mpc", env=plain_env)
    np.testing.assert_array_equal(run(wrapped, 2, 4, 60)[0], run(plain, 2, 4, 60)[0])

    def iae(name: str) -> float:
        env = gymnasium.make_vec("WMRSlip-v0", num_envs=1, vectorization_mode="vector_entry_point", scenario="paper", latency=3)
        _, errors = run(make_agent(name, env=env), 1, 0, 400, scenario="paper", latency=3)
        return float(np.abs(errors).sum() * 0.01)

    compensated, late = iae("mpc-predicted"), iae("mpc")
    assert compensated < 0.5 * late, (compensated, late)
