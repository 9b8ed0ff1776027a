"""The classical agents (baselines/) against their closed-loop designs, and the predictor protocol.

IAE here is the benchmark's (``wmr_gym.metrics``): the trapezoidal integral of |e_x| + |e_y| over the
10 s episode, from info["position_error"] (``wmr_bench.tuning.Rollout``; checked against a plain
single-env loop below).
"""

import inspect
import math
import subprocess
import sys

import gymnasium
import numpy as np
import pytest
from scipy.linalg import expm
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy

import wmr_gym
from wmr_baselines import AGENTS, FSMC, LEARNED, OPT_IN, PREDICTED, PRIVILEGED, REAL_LOOP, make_agent
from wmr_baselines.flatness import V_MIN, invert_b_rob
from wmr_bench.tuning import rollout
from wmr_gym.observation import OBS_DIM, Obs

CLASSICAL = [name for name in AGENTS if name not in (*LEARNED, *OPT_IN)]  # the MPCs: tests/test_mpc.py
DT = 0.01
OFFSET = np.array([0.1, 0.05])
OFFSET_START = {"initial_pose": (1.0 + OFFSET[0], OFFSET[1], math.pi / 2), "initial_action": (1.0, 1.0)}
"""Nominal circle, robot offset by OFFSET with the reference's heading and velocities: e(0) = OFFSET, e'(0) = 0."""


class Recorder:
    """Passes predict through to ``agent`` and keeps every commanded action."""

    def __init__(self, agent):
        self.agent, self.actions = agent, []

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        action, state = self.agent.predict(observation, state, episode_start, deterministic)
        self.actions.append(action)
        return action, state


class ModelVelocity:
    """Feeds ``agent`` the model's velocity error e' = v (cos th, sin th) - p_r' (eq. 1) instead of the measured one."""

    def __init__(self, agent):
        self.agent = agent

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        obs = np.array(observation, dtype=np.float64)
        v = obs[:, Obs.APPLIED_SPEED]
        obs[:, Obs.VELOCITY_ERROR_X] = v * obs[:, Obs.COS_HEADING] - obs[:, Obs.REF_VELOCITY_X]
        obs[:, Obs.VELOCITY_ERROR_Y] = v * obs[:, Obs.SIN_HEADING] - obs[:, Obs.REF_VELOCITY_Y]
        return self.agent.predict(obs, state, episode_start, deterministic)


def times(run):
    return np.arange(1, len(run.errors) + 1) * DT


def decay_rate(t, error, window):
    """-slope of log|error| fitted over the samples whose |error| lies in ``window`` (low, high)."""
    keep = (np.abs(error) > window[0]) & (np.abs(error) < window[1])
    assert keep.sum() > 20, "too few samples in the fitting window"
    return -np.polyfit(t[keep], np.log(np.abs(error[keep])), 1)[0]


@pytest.fixture(scope="module")
def paper_runs():
    return {name: rollout(make_agent(name), scenario="paper") for name in ("fbtc", "fsmc", "fsmc-sign")}


# --- registry ---------------------------------------------------------------------------------


def test_registry_builds_every_agent_by_name():
    assert set(AGENTS) == {"fbtc", "fsmc", "fsmc-sign", "bsmc", "bsmc-kinematic", "kanayama", "stsmc", "ppo", "residual-stsmc",
                           "distilled", "distilled-realistic", "tqc", "mpc", "mpc-oracle", *PREDICTED, *REAL_LOOP}
    for name in CLASSICAL:
        agent = make_agent(name)
        assert agent.name == name and agent.dt == DT


def test_paper_gains_are_the_defaults():
    fbtc, fsmc = make_agent("fbtc"), make_agent("fsmc")
    np.testing.assert_array_equal(fbtc.sigma_1, [4.0, 4.0])  # eq. 21: eps^2 with eps = 2
    np.testing.assert_array_equal(fbtc.sigma_2, [4.0, 4.0])  # 2 m eps with m = 1
    np.testing.assert_array_equal(fsmc.beta, [5.0, 5.0])
    np.testing.assert_array_equal(fsmc.kappa, [10.0, 10.0])
    assert fsmc.a_s == 0.2 and make_agent("fsmc-sign").a_s == 0.0
    kanayama = make_agent("kanayama", K_y=49.0)
    assert kanayama.K_th == 14.0  # 2 sqrt(K_y)


@pytest.mark.parametrize(
    ("name", "defaults"),
    [
        ("kanayama", {"K_x": 100.0, "K_y": 3600.0}),
        ("bsmc", {"c": 50.0, "h": 40.0, "beta": 0.25, "phi": 0.4}),  # its docstring's tuned set
        ("bsmc-kinematic", {"k_1": 16.0, "k_2": 32.0, "delta_1": 0.1, "delta_2": 0.2}),  # its docstring's grid optimum
        ("stsmc", {"beta": 30.0, "disturbance_rate_bound": 40.0, "z_max": 5.0}),
    ],
)
def test_the_swept_gains_are_the_defaults_their_docstrings_state(name, defaults):
    agent = make_agent(name)
    assert {gain: getattr(agent, gain) for gain in defaults} == defaults
    assert agent.dt == 0.01 and getattr(agent, "v_min", V_MIN) == V_MIN
    if name == "stsmc":  # k_1 = 1.5 sqrt(L), k_2 = 1.1 L (Levant's choice for the bound L)
        assert (agent.k_1, agent.k_2) == pytest.approx((1.5 * math.sqrt(40.0), 44.0), rel=1e-12)


def test_an_agents_repr_names_its_law_and_every_gain():
    agent = make_agent("bsmc-kinematic", k_1=8.0)
    assert repr(agent) == "KinematicBSMC(dt=0.01, k_1=8.0, k_2=32.0, delta_1=0.1, delta_2=0.2)"


@pytest.mark.parametrize(
    ("name", "gains", "message"),
    [
        ("lqr", {}, "unknown agent"),
        ("fsmc", {"kapa_1": 3.0}, "kapa_1"),
        ("fsmc", {"kappa_1": -1.0}, "kappa_1"),
        ("fbtc", {"eps_xc": float("nan")}, "eps_xc"),
        ("stsmc", {"dt": 0.0}, "dt"),
        ("bsmc", {"phi": 0.0}, "phi"),
        ("bsmc-kinematic", {"delta_2": 0.0}, "delta_2"),
        ("fsmc-sign", {"a_s": 0.1}, "a_s"),
    ],
)
def test_bad_names_and_gains_raise_value_error_naming_them(name, gains, message):
    with pytest.raises(ValueError, match=message):
        make_agent(name, **gains)


@pytest.mark.parametrize("name", CLASSICAL)
def test_every_gain_of_every_agent_is_checked_and_named_and_kept(name):
    """Each constructor argument: a negative value is refused by a ValueError that begins with its name,
    and an accepted value is the one the agent keeps (as a float, in the attribute of that name where the
    law stores it by name)."""
    law = type(make_agent(name))
    parameters = [p for p in inspect.signature(law.__init__).parameters if p != "self"]
    assert parameters, name
    for parameter in parameters:
        with pytest.raises(ValueError, match=rf"^{parameter} must be"):
            law(**{parameter: -1.0})
        if parameter in vars(law()):
            value = 0.25 if parameter != "dt" else 0.02
            assert getattr(law(**{parameter: value}), parameter) == value, parameter


def test_import_wmr_baselines_imports_neither_torch_nor_wmr_train():
    code = "import sys, wmr_baselines; assert 'torch' not in sys.modules and 'wmr_train' not in sys.modules, sorted(sys.modules)"
    subprocess.run([sys.executable, "-c", code], check=True)


# --- nominal scenario: the closed-loop designs ---------------------------------------------------


@pytest.mark.parametrize("name", [name for name in CLASSICAL if name != "fsmc-sign"])
def test_nominal_start_on_reference_stays_on_it(name):
    assert rollout(make_agent(name), scenario="nominal").iae()[0] < 1e-3


def test_fsmc_sign_on_reference_chatters_in_its_discrete_band_that_shrinks_with_dt():
    """sgn (eq. 37) switches on round-off, so the start on the reference chatters: per step s moves by
    kappa dt, so |e| stays below kappa dt / beta (0.02 m); the IAE is proportional to dt, above 1e-3
    at dt = 10 ms (see the report), so the 1e-3 bound of the others does not apply."""
    coarse = rollout(make_agent("fsmc-sign"), scenario="nominal")
    assert np.abs(coarse.errors).max() < 10.0 * DT / 5.0
    fine = rollout(make_agent("fsmc-sign", dt=DT / 4), scenario="nominal", dt=DT / 4, max_episode_steps=4000)
    assert fine.iae()[0] < 0.4 * coarse.iae()[0]


@pytest.mark.parametrize(("m", "eps"), [(1.0, 2.0), (0.5, 3.0)])
def test_fbtc_error_has_the_poles_of_eq_19_20(m, eps):
    """Fit e'' = -sigma_2 e' - sigma_1 e to the measured errors: the fitted characteristic polynomial is
    eq. 19-20's (coefficients compared, as a double pole's roots are ill-conditioned), and the whole
    trajectory is the designed one."""
    run = rollout(make_agent("fbtc", m_x=m, m_y=m, eps_xc=eps, eps_yc=eps), scenario="nominal", options=OFFSET_START)
    e = run.errors[:300, 0]  # 3 s, both axes, before the error reaches round-off
    rate = (e[2:] - e[:-2]) / (2 * DT)
    acceleration = (e[2:] - 2 * e[1:-1] + e[:-2]) / DT**2
    design = np.column_stack((-rate.ravel(), -e[1:-1].ravel()))
    (sigma_2, sigma_1), *_ = np.linalg.lstsq(design, acceleration.ravel(), rcond=None)
    assert (sigma_1, sigma_2) == pytest.approx((eps**2, 2 * m * eps), rel=0.03)
    # e(t) = first row of exp(A t) (e(0), 0), A the companion matrix of eq. 19-20
    step = expm(np.array([[0.0, 1.0], [-(eps**2), -2.0 * m * eps]]) * DT)
    state, predicted = np.array([1.0, 0.0]), []
    for _ in range(len(run.errors)):
        state = step @ state
        predicted.append(state[0])
    np.testing.assert_allclose(run.errors[:, 0], np.outer(predicted, OFFSET), atol=0.03 * OFFSET.max())


@pytest.mark.parametrize(
    ("name", "gains", "beta"), [("fsmc", {}, 5.0), ("fsmc", {"beta_1": 3.0, "beta_2": 3.0}, 3.0), ("stsmc", {"beta": 5.0}, 5.0)]
)
def test_sliding_controllers_decay_at_the_surface_slope_beta(name, gains, beta):
    """On the surface s = 0 (eq. 28-29) e' = -beta e: once s is reached, |e| decays at the rate beta."""
    agent = make_agent(name, **gains)
    run = rollout(agent, scenario="nominal", options=OFFSET_START)
    for axis in range(2):
        rate = decay_rate(times(run), run.errors[:, 0, axis], (1e-3 * OFFSET[axis], 0.2 * OFFSET[axis]))
        assert rate == pytest.approx(beta, rel=0.05)


def flat_command(obs, a_x, a_y, v_min=V_MIN):
    """(v, omega) of eq. 12 and 15 written out: u = B_rob^-1 a, v_k = v + u_r1 dt, omega = u_r2."""
    c, s, v = obs[Obs.COS_HEADING], obs[Obs.SIN_HEADING], obs[Obs.APPLIED_SPEED]
    guarded = math.copysign(max(abs(v), v_min), 1.0 if v >= 0.0 else -1.0)
    return v + (c * a_x + s * a_y) * DT, (-s * a_x + c * a_y) / guarded


@pytest.mark.parametrize("scale", [0.3, 0.9, 1.5, 4.0, -0.6, -2.5])
def test_fsmc_saturates_s_over_a_s_outside_the_boundary_layer(scale):
    """eq. 35-38: a = p_r'' - beta e' - kappa Sat(s / a_s) with Sat(z) = z for |z| <= 1 and sgn(z) beyond; so
    outside the layer (|s| > a_s) FSMC is the pure sgn law (fsmc-sign) and inside it is linear in s."""
    beta, kappa, a_s = np.array([5.0, 4.0]), np.array([10.0, 7.0]), 0.2
    obs = np.zeros(OBS_DIM)
    obs[[Obs.ERROR_X, Obs.ERROR_Y]] = [0.01, -0.02]
    obs[[Obs.COS_HEADING, Obs.SIN_HEADING]] = [math.cos(0.7), math.sin(0.7)]
    obs[[Obs.REF_ACCELERATION_X, Obs.REF_ACCELERATION_Y]] = [-0.8, 0.3]
    obs[Obs.APPLIED_SPEED] = 1.3
    s = np.array([scale, -0.5 * scale]) * a_s  # the sliding variables wanted, per axis
    obs[[Obs.VELOCITY_ERROR_X, Obs.VELOCITY_ERROR_Y]] = s - beta * obs[[Obs.ERROR_X, Obs.ERROR_Y]]  # s = e' + beta e
    gains = {"beta_1": beta[0], "beta_2": beta[1], "kappa_1": kappa[0], "kappa_2": kappa[1]}
    saturated = np.clip(s / a_s, -1.0, 1.0)
    a = obs[[Obs.REF_ACCELERATION_X, Obs.REF_ACCELERATION_Y]] - beta * obs[[Obs.VELOCITY_ERROR_X, Obs.VELOCITY_ERROR_Y]] - kappa * saturated
    action, _ = FSMC(**gains, a_s=a_s).predict(obs)
    np.testing.assert_allclose(action, flat_command(obs, *a), rtol=1e-6)
    outside = np.abs(s) > a_s
    sign_action, _ = FSMC(**gains, a_s=0.0).predict(obs)
    assert np.allclose(action, sign_action, rtol=1e-6) == outside.all()


def test_stsmc_is_the_super_twisting_law_with_its_integral_clamped():
    """a = p_r'' - beta e' - k_1 sqrt|s| sgn(s) + z, z_next = clip(z - k_2 sgn(s) dt, +-z_max) (Levant's
    super-twisting on s = e' + beta e); on the surface s = 0 the integral stops; a state beyond the clamp
    acts as the clamp, on either side."""
    agent = make_agent("stsmc")
    beta, k_1, k_2, z_max = agent.beta, agent.k_1, agent.k_2, agent.z_max
    obs = np.zeros(OBS_DIM)
    obs[[Obs.ERROR_X, Obs.ERROR_Y, Obs.VELOCITY_ERROR_X, Obs.VELOCITY_ERROR_Y]] = [0.02, -0.01, 0.1, -0.3]
    obs[[Obs.COS_HEADING, Obs.SIN_HEADING]] = [math.cos(-0.4), math.sin(-0.4)]
    obs[[Obs.REF_ACCELERATION_X, Obs.REF_ACCELERATION_Y]] = [0.5, -0.2]
    obs[Obs.APPLIED_SPEED] = 1.1
    e, e_rate = obs[[Obs.ERROR_X, Obs.ERROR_Y]], obs[[Obs.VELOCITY_ERROR_X, Obs.VELOCITY_ERROR_Y]]
    s = e_rate + beta * e  # (0.7, -0.6)
    z = np.array([0.3, -0.2])
    a = obs[[Obs.REF_ACCELERATION_X, Obs.REF_ACCELERATION_Y]] - beta * e_rate - k_1 * np.sqrt(np.abs(s)) * np.sign(s) + z
    action, state = agent.predict(obs, z[None, :])
    np.testing.assert_allclose(action, flat_command(obs, *a), rtol=1e-6)
    np.testing.assert_allclose(state[0], z - k_2 * np.sign(s) * DT, rtol=1e-12)
    _, pushed = agent.predict(obs, np.array([[-z_max + 0.1, z_max - 0.1]]))  # s drives z_x down and z_y up, past the clamp
    np.testing.assert_array_equal(pushed[0], [-z_max, z_max])
    on_surface = obs.copy()
    on_surface[[Obs.ERROR_X, Obs.ERROR_Y, Obs.VELOCITY_ERROR_X, Obs.VELOCITY_ERROR_Y]] = 0.0
    np.testing.assert_array_equal(agent.predict(on_surface, z[None, :])[1][0], z)
    beyond = agent.predict(obs, np.array([[1e300, -1e300]]))[0]
    np.testing.assert_array_equal(beyond, agent.predict(obs, np.array([[z_max, -z_max]]))[0])
    at_clamp = agent.predict(on_surface, np.full((1, 2), z_max))[0]
    np.testing.assert_array_equal(agent.predict(on_surface, np.full((1, 2), 1e300))[0], at_clamp)  # s = 0, both beyond on one side


def test_kanayama_is_kanayama_s_law_on_the_robot_frame_errors():
    """v = v_r cos(theta_e) + K_x x_e, omega = w_r + v_r (K_y y_e + K_th sin(theta_e)) (Kanayama et al. 1990),
    with v_r = |p_r'| and w_r = (x_r' y_r'' - y_r' x_r'') / v_r^2 (eq. 10-11)."""
    obs = np.zeros(OBS_DIM)
    theta_e = 0.6
    obs[[Obs.REF_VELOCITY_X, Obs.REF_VELOCITY_Y, Obs.REF_ACCELERATION_X, Obs.REF_ACCELERATION_Y]] = [0.6, 0.8, -0.3, 0.5]
    obs[[Obs.ROBOT_ERROR_X, Obs.ROBOT_ERROR_Y]] = [0.01, -0.02]
    obs[[Obs.SIN_HEADING_ERROR, Obs.COS_HEADING_ERROR]] = [math.sin(theta_e), math.cos(theta_e)]
    agent = make_agent("kanayama", K_x=3.0, K_y=16.0)
    v_r, w_r = 1.0, (0.6 * 0.5 - 0.8 * -0.3) / 1.0
    (v, omega), _ = agent.predict(obs)
    assert v == pytest.approx(v_r * math.cos(theta_e) + 3.0 * 0.01, rel=1e-6)
    assert omega == pytest.approx(w_r + v_r * (16.0 * -0.02 + 8.0 * math.sin(theta_e)), rel=1e-6)


def test_episode_start_may_be_any_array_of_n_flags_and_a_stateless_agent_ignores_a_state():
    """episode_start as SB3's recurrent policies and VecEnv dones give it: floats, or a column (n, 1); a
    stateless agent returns None for any state it is handed (the state is opaque to the caller)."""
    agent = make_agent("stsmc")
    obs = np.zeros((2, OBS_DIM))
    obs[:, Obs.APPLIED_SPEED] = 1.0
    state = np.array([[0.5, -0.5], [1.0, 2.0]])
    expected = agent.predict(obs, state, episode_start=np.array([True, False]))
    for flags in (np.array([1.0, 0.0]), np.array([[1.0], [0.0]]), [1, 0]):
        got = agent.predict(obs, state, episode_start=flags)
        np.testing.assert_array_equal(got[0], expected[0])
        np.testing.assert_array_equal(got[1], expected[1])
    np.testing.assert_array_equal(expected[1][0], [0.0, 0.0])  # row 0 restarted, row 1 carried
    assert make_agent("fsmc").predict(obs, np.ones((2, 1)))[1] is None


def test_the_initial_state_is_zeros_of_the_state_size_or_none():
    assert make_agent("stsmc").initial_state(3).tolist() == [[0.0, 0.0]] * 3
    assert make_agent("fsmc").initial_state(3) is None


@pytest.mark.parametrize("a_s", [0.0, 1.0, 2.5])
def test_on_the_surface_the_switching_term_vanishes_for_any_boundary_layer(a_s):
    """s = 0 (e = e' = 0): Sat(0) = sgn(0) = 0, so a = p_r'' whatever a_s, the pure sgn law (a_s = 0) included;
    and for any a_s > 0, |s| < a_s is inside the layer: kappa s / a_s, not kappa sgn(s)."""
    obs = np.zeros(OBS_DIM)
    obs[[Obs.COS_HEADING, Obs.SIN_HEADING]] = [math.cos(1.1), math.sin(1.1)]
    obs[[Obs.REF_ACCELERATION_X, Obs.REF_ACCELERATION_Y]] = [-0.4, 0.9]
    obs[Obs.APPLIED_SPEED] = 0.8
    action, _ = FSMC(a_s=a_s).predict(obs)
    np.testing.assert_allclose(action, flat_command(obs, -0.4, 0.9), rtol=1e-6)
    if a_s > 0.0:
        inside = obs.copy()
        inside[[Obs.VELOCITY_ERROR_X, Obs.VELOCITY_ERROR_Y]] = [0.3 * a_s, -0.5 * a_s]  # s = e' with e = 0
        a = inside[[Obs.REF_ACCELERATION_X, Obs.REF_ACCELERATION_Y]] - 5.0 * inside[[Obs.VELOCITY_ERROR_X, Obs.VELOCITY_ERROR_Y]] \
            - 10.0 * np.array([0.3, -0.5])
        np.testing.assert_allclose(FSMC(a_s=a_s).predict(inside)[0], flat_command(inside, *a), rtol=1e-6)


@pytest.mark.parametrize("name", ["fbtc", "fsmc", "stsmc"])
@pytest.mark.parametrize("v", [1.3, -0.9, 0.2, -0.1, 0.0])
def test_flatness_laws_divide_by_v_floored_at_v_min_keeping_its_sign(name, v):
    """eq. 15 with the v = 0 guard: omega = (-sin th a_x + cos th a_y) / (sign(v) max(|v|, v_min)), sign(0) = +1;
    the flat acceleration a is read back from the agent's own v command (a along the heading: u_r1)."""
    obs = np.zeros(OBS_DIM)
    obs[[Obs.ERROR_X, Obs.ERROR_Y, Obs.VELOCITY_ERROR_X, Obs.VELOCITY_ERROR_Y]] = [0.05, -0.03, 0.2, 0.1]
    obs[[Obs.COS_HEADING, Obs.SIN_HEADING]] = [math.cos(2.0), math.sin(2.0)]
    obs[[Obs.REF_ACCELERATION_X, Obs.REF_ACCELERATION_Y]] = [0.4, -0.6]
    obs[Obs.APPLIED_SPEED] = v
    (v_cmd, omega), _ = make_agent(name).predict(obs)
    rotated_turn = omega * math.copysign(max(abs(v), V_MIN), 1.0 if v >= 0.0 else -1.0)  # -sin a_x + cos a_y
    along = (v_cmd - v) / DT  # cos a_x + sin a_y
    c, s = obs[Obs.COS_HEADING], obs[Obs.SIN_HEADING]
    a_x, a_y = c * along - s * rotated_turn, s * along + c * rotated_turn
    obs_near = obs.copy()
    obs_near[Obs.APPLIED_SPEED] = 2.0  # the same errors at a speed above v_min: the same flat acceleration
    (v_near, omega_near), _ = make_agent(name).predict(obs_near)
    assert (v_near - 2.0) / DT == pytest.approx(along, rel=1e-4, abs=1e-4)
    assert omega_near * 2.0 == pytest.approx(rotated_turn, rel=1e-4, abs=1e-4)
    assert math.hypot(a_x, a_y) > 0.1


def test_fsmc_sign_decays_at_beta_into_its_chattering_band():
    """A 1 m offset: after reaching s = 0 the error decays at the rate beta (the chattering perturbs the
    fit, hence 10%) until it enters the band |e| < kappa dt / beta it then stays in."""
    start = {"initial_pose": (2.0, 0.5, math.pi / 2), "initial_action": (1.0, 1.0)}
    run = rollout(make_agent("fsmc-sign"), scenario="nominal", options=start)
    for axis in range(2):
        assert decay_rate(times(run), run.errors[:, 0, axis], (0.02, 0.2)) == pytest.approx(5.0, rel=0.1)
    assert np.abs(run.errors[300:, 0]).max() < 10.0 * DT / 5.0


@pytest.mark.parametrize(("pose", "robot_error"), [((1.002, 0.0), (0.0, 0.002)), ((1.0, -0.002), (0.002, 0.0))], ids=["lateral", "behind"])
def test_kanayama_follows_its_sampled_linearization(pose, robot_error):
    """Small offset on the unit circle (v_r = w_r = 1): the error is that of the error kinematics linearized
    about zero, x_e' = w_r y_e - dv, y_e' = -w_r x_e + v_r th_e, th_e' = -d omega, under dv = K_x x_e,
    d omega = v_r (K_y y_e + K_th th_e), held over each step (zero-order hold, exact discretization).
    The offset (2 mm, K_y 2 mm = 7 rad/s of turn) keeps the wheels inside their limits."""
    agent = make_agent("kanayama")
    run = rollout(agent, scenario="nominal", options={"initial_pose": (*pose, math.pi / 2), "initial_action": (1.0, 1.0)})
    open_loop = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 1.0], [0.0, 0.0, 0.0]])
    inputs = np.array([[-1.0, 0.0], [0.0, 0.0], [0.0, -1.0]])
    gain = np.array([[agent.K_x, 0.0, 0.0], [0.0, agent.K_y, agent.K_th]])
    augmented = np.zeros((5, 5))
    augmented[:3, :3], augmented[:3, 3:] = open_loop * DT, inputs * DT
    hold = expm(augmented)
    step = hold[:3, :3] + hold[:3, 3:] @ gain
    state, predicted = np.array([*robot_error, 0.0]), []
    for _ in range(len(run.errors)):
        state = step @ state
        predicted.append(np.hypot(state[0], state[1]))
    np.testing.assert_allclose(np.hypot(*run.errors[:, 0].T), predicted, atol=0.03 * 0.002)
    assert max(abs(np.linalg.eigvals(step))) < 1.0


def test_bsmc_kinematic_law_realizes_its_reaching_law():
    """The Lyapunov argument, checked pointwise: at random states, the commanded (v, omega) put into the
    robot-frame error kinematics (written out here) give s_1' and s_2' equal to the reaching law."""
    agent = make_agent("bsmc-kinematic")
    rng = np.random.default_rng(5)
    n = 200
    obs = np.zeros((n, OBS_DIM))
    heading_error = rng.uniform(-1.2, 1.2, n)
    ref_velocity, ref_acceleration = rng.normal(0.0, 1.0, (n, 2)), rng.normal(0.0, 1.0, (n, 2))
    obs[:, Obs.REF_VELOCITY_X], obs[:, Obs.REF_VELOCITY_Y] = ref_velocity.T
    obs[:, Obs.REF_ACCELERATION_X], obs[:, Obs.REF_ACCELERATION_Y] = ref_acceleration.T
    obs[:, Obs.ROBOT_ERROR_X], obs[:, Obs.ROBOT_ERROR_Y] = rng.uniform(-0.3, 0.3, (2, n))
    obs[:, Obs.SIN_HEADING_ERROR], obs[:, Obs.COS_HEADING_ERROR] = np.sin(heading_error), np.cos(heading_error)
    action, _ = agent.predict(obs)
    v, omega = action[:, 0].astype(float), action[:, 1].astype(float)
    x_e, y_e = obs[:, Obs.ROBOT_ERROR_X], obs[:, Obs.ROBOT_ERROR_Y]
    v_r = np.hypot(*ref_velocity.T)
    w_r = (ref_velocity[:, 0] * ref_acceleration[:, 1] - ref_velocity[:, 1] * ref_acceleration[:, 0]) / v_r**2
    v_r_rate = (ref_velocity * ref_acceleration).sum(axis=1) / v_r
    x_e_rate = omega * y_e - v + v_r * np.cos(heading_error)
    y_e_rate = -omega * x_e + v_r * np.sin(heading_error)
    theta_e_rate = w_r - omega
    s_1, s_2 = x_e, heading_error + np.arctan(v_r * y_e)
    s_2_rate = theta_e_rate + (v_r_rate * y_e + v_r * y_e_rate) / (1.0 + (v_r * y_e) ** 2)
    valid = 1.0 + v_r / (1.0 + (v_r * y_e) ** 2) * x_e > 0.2  # away from the divisor guard
    assert valid.sum() > 150
    np.testing.assert_allclose(x_e_rate, -agent.k_1 * s_1 / (np.abs(s_1) + agent.delta_1), atol=1e-4 * agent.k_1)
    np.testing.assert_allclose(s_2_rate[valid], (-agent.k_2 * s_2 / (np.abs(s_2) + agent.delta_2))[valid], atol=1e-4 * agent.k_2)


def test_bsmc_kinematic_lateral_error_decays_at_v_r_squared_on_the_surfaces():
    """On s_1 = s_2 = 0, y_e' = -v_r^2 y_e / sqrt(1 + v_r^2 y_e^2): rate v_r^2 = 1 on the unit circle."""
    start = {"initial_pose": (1.2, 0.0, math.pi / 2), "initial_action": (1.0, 1.0)}
    run = rollout(make_agent("bsmc-kinematic"), scenario="nominal", options=start)
    distance = np.hypot(*run.errors[:, 0].T)
    assert decay_rate(times(run), distance, (1e-4, 0.03)) == pytest.approx(1.0, rel=0.05)


def random_flat_states(n, seed):
    """Observations (n, OBS_DIM) with random e, e', heading, p_r'' and applied |v| >= V_MIN (clear of the guard)."""
    rng = np.random.default_rng(seed)
    obs = np.zeros((n, OBS_DIM))
    theta = rng.uniform(-math.pi, math.pi, n)
    obs[:, Obs.COS_HEADING], obs[:, Obs.SIN_HEADING] = np.cos(theta), np.sin(theta)
    obs[:, [Obs.ERROR_X, Obs.ERROR_Y]] = rng.normal(0.0, 0.1, (n, 2))
    obs[:, [Obs.VELOCITY_ERROR_X, Obs.VELOCITY_ERROR_Y]] = rng.normal(0.0, 0.5, (n, 2))
    obs[:, [Obs.REF_ACCELERATION_X, Obs.REF_ACCELERATION_Y]] = rng.normal(0.0, 1.0, (n, 2))
    obs[:, Obs.APPLIED_SPEED] = rng.choice([-1.0, 1.0], n) * rng.uniform(V_MIN, 3.0, n)
    return obs


def test_bsmc_law_realizes_liu_reaching_law_and_its_lyapunov_bound():
    """At random states, the command put through the extended kinematics (eq. 12-14, B_rob written out
    here) gives sigma' = -h (sigma + beta Sat(sigma / phi)) per axis, sigma = e' + c e; and then
    V = (e^2 + sigma^2) / 2 has V' <= -lambda_min(M) (e^2 + sigma^2), M = [[c, -1/2], [-1/2, h]]."""
    agent = make_agent("bsmc")
    obs = random_flat_states(300, seed=3)
    action, _ = agent.predict(obs)
    v, omega = obs[:, Obs.APPLIED_SPEED], action[:, 1].astype(float)
    u_r1 = (action[:, 0].astype(float) - v) / DT  # the dynamic extension, v' = u_r1 (eq. 12)
    c, s = obs[:, Obs.COS_HEADING], obs[:, Obs.SIN_HEADING]
    flat_acceleration = np.stack((c * u_r1 - v * s * omega, s * u_r1 + v * c * omega), axis=1)  # B_rob u (eq. 13-14)
    e, e_rate = obs[:, [Obs.ERROR_X, Obs.ERROR_Y]], obs[:, [Obs.VELOCITY_ERROR_X, Obs.VELOCITY_ERROR_Y]]
    e_acceleration = flat_acceleration - obs[:, [Obs.REF_ACCELERATION_X, Obs.REF_ACCELERATION_Y]]
    sigma = e_rate + agent.c * e
    sigma_rate = e_acceleration + agent.c * e_rate
    expected = -agent.h * (sigma + agent.beta * np.clip(sigma / agent.phi, -1.0, 1.0))
    np.testing.assert_allclose(sigma_rate, expected, rtol=1e-4, atol=1e-3)  # float32 actions
    assert (np.abs(sigma) > agent.phi).any() and (np.abs(sigma) < agent.phi).any()  # both sides of the layer
    v_rate = e * e_rate + sigma * expected
    bound = np.linalg.eigvalsh([[agent.c, -0.5], [-0.5, agent.h]])[0]
    assert bound > 0
    assert (v_rate <= -bound * (e**2 + sigma**2) + 1e-12).all()


@pytest.mark.parametrize("c", [5.0, 10.0])
def test_bsmc_decays_at_its_stated_rate(c):
    """Inside the boundary layer the nominal error obeys e'' + (c + H) e' + c H e = 0, H = h (1 + beta / phi):
    once sigma has reached the layer, |e| decays at the slower rate min(c, H), here c (H = 65 1/s at the
    default h, beta, phi). The defaults' c = 50 1/s is too close to the 100 Hz sampling for the
    continuous-time rate to hold (see the module docstring)."""
    agent = make_agent("bsmc", c=c)
    run = rollout(agent, scenario="nominal", options=OFFSET_START)
    rate = min(agent.c, agent.h * (1.0 + agent.beta / agent.phi))
    assert rate == c
    for axis in range(2):
        fitted = decay_rate(times(run), run.errors[:, 0, axis], (1e-3 * OFFSET[axis], 0.2 * OFFSET[axis]))
        assert fitted == pytest.approx(rate, rel=0.05)


def test_bsmc_finishes_the_paper_scenario_within_three_times_fsmc(paper_runs):
    run = rollout(make_agent("bsmc"), scenario="paper")
    assert not run.terminated[0] and run.iae()[0] < 3 * paper_runs["fsmc"].iae()[0]


def test_measured_velocity_error_is_what_lets_bsmc_see_the_wind():
    seen, blind = (rollout(agent, scenario="paper").iae()[0] for agent in (make_agent("bsmc"), ModelVelocity(make_agent("bsmc"))))
    assert blind > 10 * seen


# --- paper scenario (section IV) ----------------------------------------------------------------


def test_paper_fsmc_iae_is_ten_times_lower_than_fbtc(paper_runs):
    assert paper_runs["fsmc"].iae()[0] * 10 < paper_runs["fbtc"].iae()[0]


def test_boundary_layer_cuts_chattering(paper_runs):
    assert paper_runs["fsmc"].figure("chattering")[0] * 5 < paper_runs["fsmc-sign"].figure("chattering")[0]


def test_measured_velocity_error_is_what_lets_fsmc_see_the_wind(paper_runs):
    blind = rollout(ModelVelocity(make_agent("fsmc")), scenario="paper")
    assert blind.iae()[0] > 10 * paper_runs["fsmc"].iae()[0]


# --- singularity of B_rob (eq. 14) ---------------------------------------------------------------


def test_b_rob_inverse_is_exact_away_from_zero_speed_and_finite_at_it():
    rng = np.random.default_rng(0)
    theta, a_x, a_y = rng.uniform(-math.pi, math.pi, 50), rng.normal(size=50), rng.normal(size=50)
    v = rng.choice([-1.0, 1.0], 50) * rng.uniform(V_MIN, 4.0, 50)
    u_1, u_2 = invert_b_rob(np.cos(theta), np.sin(theta), v, a_x, a_y, V_MIN)
    for k in range(50):
        b_rob = np.array([[math.cos(theta[k]), -v[k] * math.sin(theta[k])], [math.sin(theta[k]), v[k] * math.cos(theta[k])]])  # eq. 14
        np.testing.assert_allclose(b_rob @ (u_1[k], u_2[k]), (a_x[k], a_y[k]), atol=1e-12)
    _, omega = invert_b_rob(np.ones(3), np.zeros(3), np.array([0.0, 1e-9, -1e-9]), np.zeros(3), np.ones(3), V_MIN)
    np.testing.assert_allclose(omega, [1 / V_MIN, 1 / V_MIN, -1 / V_MIN])


@pytest.mark.parametrize("name", CLASSICAL)
@pytest.mark.parametrize("options", [None, {"initial_action": (0.0, 0.0)}], ids=["v-through-zero", "standing-start"])
def test_paper_scenario_actions_stay_finite(name, options):
    recorder = Recorder(make_agent(name))
    run = rollout(recorder, scenario="paper", options=options)
    assert np.isfinite(np.array(recorder.actions)).all()
    if name != "kanayama":  # Kanayama's v stays near v_r: only the wind-compensating laws reverse
        assert (np.diff(np.sign(run.actions[:, 0, 0])) != 0).any(), "applied v never crossed zero: the test lost its point"


# --- predictor protocol -----------------------------------------------------------------------


@pytest.fixture(scope="module")
def varied_observations():
    env = gymnasium.make_vec(wmr_gym.ENV_ID, num_envs=8, vectorization_mode="vector_entry_point")
    obs, _ = env.reset(seed=7)
    agent, state, observations = make_agent("fsmc"), None, [obs]
    for _ in range(40):
        action, state = agent.predict(obs, state)
        obs, *_ = env.step(action)
        observations.append(obs)
    return np.concatenate(observations[::8])


@pytest.mark.parametrize("name", CLASSICAL)
def test_a_batch_gives_the_actions_of_single_calls(name, varied_observations):
    agent = make_agent(name)
    n = len(varied_observations)
    state = None if agent.state_dim == 0 else np.random.default_rng(1).normal(0.0, 5.0, (n, agent.state_dim))
    actions, states = agent.predict(varied_observations, state)
    assert actions.shape == (n, 2) and actions.dtype == np.float32
    for k in range(n):
        single, single_state = agent.predict(varied_observations[k], None if state is None else state[k : k + 1])
        assert single.shape == (2,)
        np.testing.assert_allclose(single, actions[k], rtol=1e-6, atol=1e-6)
        if state is not None:
            np.testing.assert_allclose(single_state[0], states[k], rtol=1e-12)


@pytest.mark.parametrize("name", CLASSICAL)
def test_episode_start_resets_the_state(name, varied_observations):
    """A stateful agent restarts the rows whose episode starts and carries the others; a stateless one
    (state_dim 0: the observation carries all it needs) returns no state and acts on the observation
    alone, so episode_start and the calls before change nothing."""
    agent = make_agent(name)
    obs = varied_observations[:2]
    state = None
    first = agent.predict(obs)[0]
    for _ in range(30):
        _, state = agent.predict(obs, state)
    if agent.state_dim == 0:
        restarted, after = agent.predict(obs, state, episode_start=np.array([True, False]))
        assert state is None and after is None
        np.testing.assert_array_equal(restarted, first)
        assert not np.array_equal(restarted[0], restarted[1]), "both rows act alike: the test cannot tell them apart"
        return
    assert np.abs(state).min() > 0, "the state never moved: the reset is not tested"
    kept = state.copy()
    action, after = agent.predict(obs, state, episode_start=np.array([True, False]))
    fresh, fresh_state = agent.predict(obs[:1])
    carried, _ = agent.predict(obs[1:], kept[1:])
    np.testing.assert_array_equal(state, kept)  # the caller's state is not modified
    np.testing.assert_array_equal(action[0], fresh[0])
    np.testing.assert_array_equal(after[0], fresh_state[0])
    np.testing.assert_array_equal(action[1], carried[0])
    assert not np.array_equal(carried[0], agent.predict(obs[1:])[0][0]), "state has no effect on the action"


@pytest.mark.parametrize(
    ("observation", "state", "message"),
    [
        (np.zeros(OBS_DIM - 1), None, "observation"),
        (np.full(OBS_DIM, np.nan), None, "finite"),
        (np.zeros((2, OBS_DIM)), np.zeros((3, 2)), "state"),
        (np.full(OBS_DIM, "1"), None, "observation must hold real numbers"),
        (np.zeros(OBS_DIM) + 1j, None, "observation must hold real numbers"),
        (np.zeros(OBS_DIM, dtype=bool), None, "observation must hold real numbers"),
        (np.zeros((1, 1, OBS_DIM)), None, "observation must have shape"),
        (np.zeros((2, OBS_DIM)), np.full((2, 2), np.nan), "state must be finite"),
        (np.zeros((2, OBS_DIM)), np.full((2, 2), "0"), "state must hold real numbers"),
    ],
)
def test_bad_inputs_raise_value_error(observation, state, message):
    with pytest.raises(ValueError, match=message):
        make_agent("stsmc").predict(observation, state)


@pytest.mark.parametrize("name", CLASSICAL)
@pytest.mark.parametrize("magnitude", [1e-300, 1e10, 1e150, 1e300, np.finfo(np.float64).max])
def test_extreme_finite_observations_give_finite_actions(name, magnitude):
    """Every entry at +-magnitude (signs varied), the trigonometric ones at +-1: the saturations of
    wmr_baselines.base keep each law finite, and the command within COMMAND_LIMIT."""
    from wmr_baselines.base import COMMAND_LIMIT

    signs = np.where(np.random.default_rng(0).random((64, OBS_DIM)) < 0.5, -1.0, 1.0)
    observation = signs * magnitude
    observation[:, [Obs.COS_HEADING, Obs.SIN_HEADING, Obs.SIN_HEADING_ERROR, Obs.COS_HEADING_ERROR]] = signs[:, :4]
    agent = make_agent(name)
    state = None if agent.state_dim == 0 else np.full((64, agent.state_dim), 1e300)
    action, _ = agent.predict(observation, state=state)
    assert np.isfinite(action).all() and np.abs(action).max() <= COMMAND_LIMIT


@pytest.mark.parametrize("gains", [{"dt": 5.0}, {"dt": True}, {"v_min": 1e-300}, {"beta": 1e40}, {"z_max": 1e300}])
def test_gains_beyond_their_limits_are_refused_by_name(gains):
    with pytest.raises(ValueError, match=next(iter(gains))):
        make_agent("stsmc", **gains)


def test_rollout_iae_matches_a_single_env_loop():
    """The vector-env rollout helper against gymnasium.make and info['position_error'] summed by hand."""
    agent = make_agent("stsmc")
    env = gymnasium.make(wmr_gym.ENV_ID, scenario="paper")
    obs, info = env.reset(seed=0)
    state, done, iae = None, False, 0.0
    while not done:
        before = np.abs(info["position_error"]).sum()
        action, state = agent.predict(obs, state)
        obs, _, terminated, truncated, info = env.step(action)
        iae += (before + np.abs(info["position_error"]).sum()) / 2 * DT  # trapezoid
        done = terminated or truncated
    assert rollout(agent, scenario="paper").iae()[0] == pytest.approx(iae, rel=1e-6)


@pytest.mark.parametrize("name", [name for name in AGENTS if name not in PRIVILEGED])  # the oracle needs the env's preview
def test_evaluate_policy_runs_each_agent_on_an_sb3_vec_env(name):
    if name == "ppo":
        agent_module = pytest.importorskip("wmr_train.agent")
        if not agent_module.shipped_model_available():
            pytest.skip("no shipped PPO model under train/models/ yet")
    vec_env = make_vec_env(wmr_gym.ENV_ID, n_envs=2, seed=0, env_kwargs={"max_episode_steps": 100})
    rewards, lengths = evaluate_policy(make_agent(name), vec_env, n_eval_episodes=2, return_episode_rewards=True)
    assert lengths == [100, 100] and np.isfinite(rewards).all()


def test_an_agent_built_for_an_env_takes_its_period():
    """With the env at dt = 0.02 s, make_agent(name, env=env) is the agent given dt = 0.02 by hand."""
    env = gymnasium.make("WMRSlip-v0", scenario="paper", dt=0.02)

    def paper_iae(agent) -> float:
        observation, _ = env.reset(seed=0)
        iae, done = 0.0, False
        while not done:
            observation, _, terminated, truncated, info = env.step(agent.predict(observation)[0])
            iae, done = iae + np.abs(info["position_error"]).sum() * 0.02, terminated or truncated
        return iae

    bound, by_hand, default = (paper_iae(a) for a in (make_agent("fsmc", env=env), FSMC(dt=0.02), FSMC()))
    assert bound == by_hand and bound != pytest.approx(default, rel=0.05)
    assert make_agent("fsmc-tuned", env=env).dt == 0.02
    with pytest.raises(ValueError, match="differs from the env's control period"):
        make_agent("fsmc", env=env, dt=0.01)
    with pytest.raises(ValueError, match="env must be a WMRSlip-v0 environment"):
        make_agent("fsmc", env=gymnasium.make("Pendulum-v1"))


def test_the_benchmark_and_the_tuning_rollouts_refuse_an_agent_with_another_period():
    from wmr_bench.episodes import Condition, run_condition
    from wmr_bench.tuning import rollout

    with pytest.raises(ValueError, match=r"agent 'fsmc' assumes a control period of 0.01 s but the env's is 0.02 s"):
        rollout(FSMC(), scenario="paper", dt=0.02)
    assert rollout(FSMC(dt=0.02), scenario="paper", dt=0.02, max_episode_steps=5).env_steps == 5
    with pytest.raises(ValueError, match=r"agent 'slow' assumes a control period of 0.02 s but the env's is 0.01 s"):
        run_condition({"fsmc": FSMC(), "slow": FSMC(dt=0.02)}, Condition("nominal"), [None])
