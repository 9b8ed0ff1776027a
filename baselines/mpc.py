"""MPC: nonlinear model-predictive control of eq. 23, the optimal-control yardstick (beyond the paper).

Every control period the agent solves, for each robot, the finite-horizon optimal-control problem

    min  sum_i h w_i (rho(x_i - x_ri) + rho(y_i - y_ri))  +  lam sum_i h (u_1i^2 + omega_i^2)
    s.t. (x, y, theta)' = eq. 23 with slip v_t = k_t v, v_s = k_s v (eq. 24), wind p, omega_s
         v' = u_1 (the dynamic extension, eq. 12), |v +- b omega| <= r * wheel_speed_limit (eq. 2-3)

over ``intervals`` intervals of h = horizon / intervals; w_i = 1 but for the last node (``terminal_weight``).
The effort term is the benchmark's P integrand (eq. 42, u = (v', omega)), so the lambda sweep of
``wmr front`` traces the IAE-P_avg trade-off itself. rho(e) = sqrt(e^2 + s^2) - s is the smoothed |e|
(s = ``smoothing``, 1 cm by default): IAE integrates |e_x| + |e_y| (eq. 42), so beyond s the cost is the
benchmark's own |e| and a large error is not squared into dominating the plan; within s it is about
e^2 / (2 s), smooth for Newton's method. s = 1 mm (closer to |e|) made IPOPT hit 20 iterations on nearly
every solve (its Hessian grows as 1 / s); s = 1 cm converges in a median of 4.

Decision variables: the speed at the interval ends v_1..v_N (v_0 is the observed applied speed; v is
piecewise linear, so u_1 = v' is constant per interval) and the turn rate omega_i per interval. The
wheel limits are linear in them and checked at both ends of every interval, where they are tightest.
Eq. 23 is integrated by ``RK4_STEPS`` Runge-Kutta steps per interval through
:func:`wmr_gym.dynamics.ground_velocity` itself (the env's eq. 23, on CasADi symbols). The command
applied is v = v_0 + u_10 dt (eq. 12 over one period, as the flatness agents integrate it) and
omega_0.

What the realistic ``mpc`` knows (the observation only, :mod:`wmr_gym.observation`):

- the pose error e and the heading; the reference is extrapolated from p_r', p_r'' at constant
  tangential acceleration and turn rate (exact on a circle; :mod:`wmr_baselines.reference_ahead`, the predictor's
  model too);
- the disturbance d = p'_measured - v (cos th, sin th): eq. 23's slip and wind as the observation
  shows them, held constant over the horizon (k_t = k_s = 0 in the model, the wind term = d);
- the angular slip omega_s estimated from two consecutive headings: (theta_k - theta_k-1) / dt minus the
  applied omega (eq. 23, third row), 0 on an episode's first step.

``mpc-oracle`` (:class:`MPCOracle`) is the same optimizer given the true k_t, k_s, omega_s, the wind
averaged over each interval and the true reference at the nodes, by
:meth:`wmr_gym.vector_env.WMRSlipVectorEnv.privileged_preview`. It is privileged: a bound, never an
agent to rank first.

Solver: IPOPT through CasADi (``nlpsol``, exact Hessian, MUMPS), each robot its own problem; the problem's
functions and derivatives are generated as C by CasADi and compiled once per process and interval count
(:func:`compilation`, by the compiler ``CC`` names, else gcc; without a working one CasADi's SX virtual machine
evaluates them, and :attr:`MPC.solver_mode` says so; lambda, the horizon, the terminal weight and the smoothing are parameters, so one
library serves a whole ``wmr front`` sweep), warm-started from the previous solve's iterate shifted by one
period (an episode's first solve, from the held last command, may take 5 x ``max_iterations``). A solve that
fails, hits ``max_iterations`` or returns a non-finite plan is replaced by the shifted previous plan (never a
NaN), and counted:
:attr:`MPC.last_fallbacks` and :attr:`MPC.last_solve_times` describe the last ``predict`` call per robot,
which ``wmr bench`` turns into each episode's fallback count and solve times.

CasADi is imported when the first problem is solved, never by ``import wmr_baselines``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from wmr_baselines.base import Agent, check_gain
from wmr_baselines.reference_ahead import reference_ahead
from wmr_gym.disturbances import Disturbance
from wmr_gym.dynamics import RobotGeometry, apply_wheel_limits, ground_velocity
from wmr_gym.observation import Obs
from wmr_gym.validation import check_integer

RK4_STEPS = 2
"""Runge-Kutta steps of eq. 23 per interval (an interval turns the heading by omega h, at most 1.5 rad
at 40 rad/s and h = 37.5 ms, 0.5 rad at the default h = 12.5 ms; typical turns are a tenth of that)."""
SCALARS = ("x_0", "y_0", "theta_0", "v_0", "omega_s", "k_t", "k_s", "lam", "horizon", "terminal_weight", "smoothing")
"""A problem's scalar parameters, before the wind of each interval and the reference at each node: the state
and disturbance now, then the cost's settings (parameters, so one compiled solver serves every lambda, horizon,
terminal weight and smoothing of an interval count)."""
PARAMETERS = len(SCALARS)
COLD_START_ITERATIONS = 5
"""An episode's first solve may take this many times ``max_iterations``: it starts from the held last command, not a plan."""
GEOMETRY = RobotGeometry()
"""The model's r, b and wheel limit: the env's defaults (the stressor ``model_mismatch`` makes the truth differ)."""
COMPILER_FLAGS = ("-O1",)
"""gcc's flags for the generated C of a problem (1.8 MB at 12 intervals, mostly the exact Hessian): -O1 compiles it
in about 8 s here and solves as fast as -O2, which takes 22 s."""


def smoothed_abs(e: Any, smoothing: Any) -> Any:
    """sqrt(e^2 + s^2) - s: |e| within s, smooth at 0."""
    import casadi

    return casadi.sqrt(e * e + smoothing * smoothing) - smoothing


def runge_kutta(field: Any, state: Any, h: Any) -> Any:
    """The state after h of state' = field(state, tau) (tau [s] from the interval's start) by :data:`RK4_STEPS` classical
    Runge-Kutta steps: eq. 23 over one interval of the horizon."""
    step = h / RK4_STEPS
    for k in range(RK4_STEPS):
        tau = k * step
        a = field(state, tau)
        b = field(state + 0.5 * step * a, tau + 0.5 * step)
        c = field(state + 0.5 * step * b, tau + 0.5 * step)
        d = field(state + step * c, tau + step)
        state = state + step / 6.0 * (a + 2 * b + 2 * c + d)
    return state


def interval_pose(pose: tuple[Any, Any, Any], speed: Any, turn: Any, slip: Disturbance, wind_x: Any, wind_y: Any, h: Any,
                  ) -> tuple[Any, Any, Any]:  # fmt: skip
    """(x, y, theta) after one interval h of eq. 23 from ``pose``, the forward speed ``speed(tau)`` and turn rate
    ``turn(tau)`` (tau from the interval's start), the slip and the interval's wind, by :func:`runge_kutta`."""
    import casadi

    def field(state: Any, tau: Any) -> Any:
        dx, dy = ground_velocity(casadi.cos(state[2]), casadi.sin(state[2]), speed(tau), slip, wind_x, wind_y)  # eq. 23
        return casadi.vertcat(dx, dy, turn(tau) + slip.omega_s)

    state = runge_kutta(field, casadi.vertcat(*pose), h)
    return state[0], state[1], state[2]


def problem(intervals: int) -> dict[str, Any]:
    """One robot's problem (module docstring) as CasADi SX: decision variables x (2N), parameters p
    (:data:`SCALARS`, then the wind (p_x, p_y) of each interval and the reference (x_r, y_r) at each node 1..N,
    relative to now), objective f and the wheel speeds g [rad/s]."""
    import casadi

    n = intervals
    z = casadi.SX.sym("z", 2 * n)
    p = casadi.SX.sym("p", PARAMETERS + 4 * n)
    speeds, turns = z[:n], z[n:]
    x, y, theta, v0, omega_s, k_t, k_s, lam, horizon, terminal_weight, smoothing = (p[i] for i in range(PARAMETERS))
    h = horizon / n
    wind = casadi.reshape(p[PARAMETERS : PARAMETERS + 2 * n], 2, n)
    ref = casadi.reshape(p[PARAMETERS + 2 * n :], 2, n)
    slip = Disturbance(k_t, k_s, omega_s, None, None, None, None)
    tracking, effort, wheels = 0, 0, []
    v_start = v0
    for i in range(n):
        v_end, omega = speeds[i], turns[i]
        rate = (v_end - v_start) / h  # u_1 of eq. 12 over the interval

        x, y, theta = interval_pose((x, y, theta), lambda tau, v_start=v_start, rate=rate: v_start + rate * tau,
                                    lambda tau, omega=omega: omega, slip, wind[0, i], wind[1, i], h)  # fmt: skip
        weight = terminal_weight if i == n - 1 else 1.0
        tracking += weight * h * (smoothed_abs(x - ref[0, i], smoothing) + smoothed_abs(y - ref[1, i], smoothing))
        effort += h * (rate * rate + omega * omega)  # eq. 42's P integrand, u = (v', omega)
        for v in (v_start, v_end):  # eq. 2-3: both wheels, at both ends of the interval
            wheels += [(v + GEOMETRY.b * omega) / GEOMETRY.r, (v - GEOMETRY.b * omega) / GEOMETRY.r]
        v_start = v_end
    scale = 1.0 / (horizon * smoothing)  # the objective near 1 for errors near the smoothing: solver tolerances in scale
    return {"x": z, "p": p, "f": scale * (tracking + lam * effort), "g": casadi.vertcat(*wheels)}


@dataclass(frozen=True)
class Compilation:
    """How a problem's functions are evaluated: ``library`` the shared library of their compiled C (None: CasADi's SX
    virtual machine evaluates the expressions), ``mode`` that said in one line, with the reason where no library works."""

    library: str | None
    mode: str


def c_compiler() -> tuple[list[str] | None, str]:
    """(the compiler command, its name for messages): ``CC`` where set (split as a shell would, so ``CC="gcc -m64"``
    works), else gcc or cc on PATH; (None, why) when none is there."""
    import os
    import shlex
    import shutil

    chosen = os.environ.get("CC", "").strip()
    if chosen:
        command = shlex.split(chosen)
        if shutil.which(command[0]) is None:
            return None, f"CC={chosen!r} is not an executable on PATH"
        return command, f"CC={chosen!r}"
    found = shutil.which("gcc") or shutil.which("cc")
    if found is None:
        return None, "CC is unset and neither gcc nor cc is on PATH"
    return [found], Path(found).name


@lru_cache(maxsize=4)
def compilation(intervals: int, builder: Any = problem) -> Compilation:
    """The problem's functions (``builder(intervals)``, by default :func:`problem`; :func:`compilation_of` calls it so that
    the plain problem has one cache entry) and their derivatives as a shared library (CasADi's C code generation, compiled with
    :data:`COMPILER_FLAGS` by :func:`c_compiler`) in a temporary folder of this process, removed at its exit, and
    loaded once by IPOPT to check it; where no compiler works, or it builds nothing loadable, the problem is evaluated
    by CasADi's SX virtual machine (about 2 x slower), and :attr:`Compilation.mode` says why."""
    import contextlib
    import multiprocessing.util
    import shutil
    import subprocess
    import tempfile

    import casadi

    interpreted = "CasADi's SX virtual machine (about 2 x slower than compiled C)"
    command, name = c_compiler()
    if command is None:
        return Compilation(None, f"{interpreted}: {name}")
    folder = tempfile.mkdtemp(prefix="wmr_mpc_")
    # removed at this process's exit, a forked worker's too (multiprocessing ends those without atexit)
    multiprocessing.util.Finalize(None, shutil.rmtree, (folder, True), exitpriority=0)
    source, library = Path(folder) / "mpc_nlp.c", Path(folder) / "mpc_nlp.so"
    reference = casadi.nlpsol("mpc", "ipopt", builder(intervals), {"print_time": False})
    with contextlib.chdir(folder):  # CasADi writes the file into the working folder and refuses a path in its name
        reference.generate_dependencies(source.name, {"with_header": False})
    try:
        built = subprocess.run([*command, "-shared", "-fPIC", *COMPILER_FLAGS, str(source), "-o", str(library)], capture_output=True,
                               text=True, timeout=600)  # fmt: skip
    except (OSError, subprocess.SubprocessError) as error:
        return Compilation(None, f"{interpreted}: {name} did not run ({type(error).__name__}: {error})")
    if built.returncode != 0:
        first = (built.stderr.strip().splitlines() or ["no message"])[0]
        return Compilation(None, f"{interpreted}: {name} failed with status {built.returncode} ({first})")
    try:
        casadi.nlpsol("mpc_check", "ipopt", str(library), {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes"}})
    except RuntimeError:
        return Compilation(None, f"{interpreted}: {name} exited 0 but wrote no loadable library")
    return Compilation(str(library), f"compiled C ({name} {' '.join(COMPILER_FLAGS)})")


def compilation_of(intervals: int, builder: Any = problem) -> Compilation:
    """:func:`compilation` of ``builder``'s problem, the plain one by :func:`compilation`'s default (one cache entry)."""
    return compilation(intervals) if builder is problem else compilation(intervals, builder)


def compiled_problem(intervals: int, builder: Any = problem) -> str | None:
    """The path of the compiled library of :func:`compilation`, None where the problem is interpreted."""
    return compilation_of(intervals, builder).library


@lru_cache(maxsize=16)
def build_solver(intervals: int, max_iterations: int, compiled: bool = True, builder: Any = problem) -> tuple[Any, np.ndarray, np.ndarray]:
    """IPOPT on one robot's problem (``builder(intervals)``: :func:`problem`, or the real-loop MPC's
    :func:`wmr_baselines.real_loop.lagged_problem`) and its constant constraint bounds.

    ``compiled``: from the compiled functions of :func:`compilation` where a C compiler works, else (and when
    False) from the SX expressions. Returns (solver, lbg, ubg): the wheel-speed bounds of g [rad/s]."""
    import casadi

    options = {"print_time": False, "error_on_fail": False,
               "ipopt": {"print_level": 0, "sb": "yes", "max_iter": max_iterations, "tol": 1e-4, "acceptable_tol": 1e-2,
                         "acceptable_iter": 2, "warm_start_init_point": "yes", "mu_init": 1e-3, "linear_solver": "mumps"}}
    library = compiled_problem(intervals, builder) if compiled else None
    solver = casadi.nlpsol("mpc", "ipopt", library if library is not None else builder(intervals), options)
    limit = GEOMETRY.wheel_speed_limit
    bounds = np.full(4 * intervals if builder is problem else builder(intervals)["g"].numel(), limit)
    return solver, -bounds, bounds


class MPC(Agent):
    """Nonlinear MPC of eq. 23 (module docstring) from the observation alone.

    lam [-]: weight of the effort integrand v'^2 + omega^2 against the smoothed |e_x| + |e_y| [m];
    horizon [s]; terminal_weight [-]: weight of the last node's error; smoothing [m]: the |e| smoothing s;
    intervals: N, the horizon's intervals; max_iterations: IPOPT iterations per solve (reaching it is a
    fallback); compiled: solve with the problem compiled to C (:func:`compiled_problem`; the same
    solution, about 2 x faster). dt [s]: the control period.
    """

    name = "mpc"
    privileged = False
    builder = staticmethod(problem)
    """The problem one robot's solve is (:func:`problem`; the real-loop MPC's adds the actuator lag)."""
    TUNING_RANGES = {"horizon": (0.12, 1.5)}
    """``wmr tune``'s range of the horizon [s]: from 12 intervals of one control period (a shorter one has intervals
    shorter than a period) to the usual 10 x the default."""

    def __init__(self, lam: float = 3e-6, horizon: float = 0.15, terminal_weight: float = 1.0, smoothing: float = 1e-2,
                 intervals: int = 12, max_iterations: int = 20, compiled: bool = True, dt: float = 0.01) -> None:  # fmt: skip
        super().__init__(dt)
        self.lam = check_gain("lam", lam, positive=False)
        self.horizon = check_gain("horizon", horizon)
        self.terminal_weight = check_gain("terminal_weight", terminal_weight, positive=False)
        self.smoothing = check_gain("smoothing", smoothing)
        self.intervals = check_integer("intervals", intervals, 1, 200)
        self.max_iterations = check_integer("max_iterations", max_iterations, 1, 1000)
        if not isinstance(compiled, bool):
            raise ValueError(f"compiled must be True or False, got {compiled!r}")
        self.compiled = compiled
        if self.horizon / self.intervals < self.dt:
            raise ValueError(f"horizon {self.horizon} s in {self.intervals} intervals is shorter than one control period {self.dt} s "
                             "per interval; use fewer intervals or a longer horizon")  # fmt: skip
        self.state_dim = 3 + 4 * self.intervals  # previous cos, sin of the heading, started flag, the plan (v_1..v_N, omega_0..),
        # the last iterate (the same layout)
        self.last_fallbacks = np.zeros(0, dtype=bool)
        self.last_solve_times = np.zeros(0)

    @property
    def interval(self) -> float:
        """h [s], one interval of the horizon."""
        return self.horizon / self.intervals

    @property
    def cost_settings(self) -> tuple[float, float, float, float]:
        """lam, horizon, terminal_weight, smoothing: the last of :data:`SCALARS`, the same for every robot."""
        return self.lam, self.horizon, self.terminal_weight, self.smoothing

    @property
    def preview_times(self) -> np.ndarray:
        """(N + 1,) the nodes' times from now [s]: what :meth:`MPCOracle.predict` needs previewed."""
        return self.interval * np.arange(self.intervals + 1)

    @property
    def solver_mode(self) -> str:
        """How IPOPT evaluates this agent's problem, in one line (compiling it here if it is not yet): ``wmr bench``
        prints it once and records it in results.json."""
        if not self.compiled:
            return "CasADi's SX virtual machine (compiled=False)"
        return compilation_of(self.intervals, self.builder).mode

    def solver(self, cold: bool = False) -> tuple[Any, np.ndarray, np.ndarray]:
        """The solver and its bounds; ``cold``: for an episode's first solve, which has no plan to start from and may
        take :data:`COLD_START_ITERATIONS` times ``max_iterations``."""
        iterations = self.max_iterations * (COLD_START_ITERATIONS if cold else 1)
        return build_solver(self.intervals, iterations, self.compiled, self.builder)

    def act(self, obs: np.ndarray, state: np.ndarray | None, preview: dict[str, np.ndarray] | None = None):
        n, count = obs.shape[0], self.intervals
        cos_th, sin_th, v0 = obs[:, Obs.COS_HEADING], obs[:, Obs.SIN_HEADING], obs[:, Obs.APPLIED_SPEED]
        started = state[:, 2] > 0.5
        held = np.concatenate((np.repeat(v0[:, None], count, 1), np.repeat(obs[:, [Obs.APPLIED_TURN_RATE]], count, 1)), 1)
        plan = np.where(started[:, None], state[:, 3 : 3 + 2 * count], held)  # the shifted previous plan: the fallback
        guess = np.where(started[:, None], state[:, 3 + 2 * count : 3 + 4 * count], held)  # the shifted last iterate: the warm start
        parameters = self.problem_parameters(obs, state, preview)
        plans, iterates, fallbacks, times = np.empty((n, 2 * count)), np.empty((n, 2 * count)), np.zeros(n, dtype=bool), np.zeros(n)
        for row in range(n):
            solver, lbg, ubg = self.solver(cold=not started[row])
            began = time.perf_counter()
            iterates[row], ok = self.solve(solver, guess[row], parameters[row], lbg, ubg)
            times[row] = time.perf_counter() - began
            fallbacks[row] = not ok
            plans[row] = iterates[row] if ok else plan[row]
        self.last_fallbacks, self.last_solve_times = fallbacks, times
        v, omega = self.command(plans, v0)
        v, omega, _, _ = apply_wheel_limits(GEOMETRY, v, omega)  # inside them but for the solver's tolerance
        next_state = np.concatenate((cos_th[:, None], sin_th[:, None], np.ones((n, 1)), self.shifted(plans), self.shifted(iterates),
                                     self.carried(v, omega)), 1)  # fmt: skip
        return v, omega, next_state

    def command(self, plans: np.ndarray, v0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(v, omega) to send from the plans (n, 2N): v = v_0 + u_10 dt (eq. 12 over one period: v' = u_1 of the first
        interval) and omega_0."""
        return v0 + (plans[:, 0] - v0) * self.dt / self.interval, plans[:, self.intervals]

    def carried(self, v: np.ndarray, omega: np.ndarray) -> np.ndarray:
        """(n, k) what the state carries after the plans beyond this class's (none here; the real-loop MPC its command)."""
        return np.zeros((v.shape[0], 0))

    def solve(self, solver: Any, guess: np.ndarray, parameters: np.ndarray, lbg: np.ndarray, ubg: np.ndarray) -> tuple[np.ndarray, bool]:
        """(the last iterate, or ``guess`` if it is not finite; whether it is a converged solve): one robot's problem.
        An unconverged iterate is never applied, but the next period's solve starts from it: a run of failures then
        continues IPOPT's progress instead of restarting it from the same stale plan."""
        try:
            result = solver(x0=guess, p=parameters, lbg=lbg, ubg=ubg)
            solution = np.asarray(result["x"]).reshape(-1)
        except RuntimeError:
            return guess, False
        if not np.isfinite(solution).all():
            return guess, False
        return solution, bool(solver.stats().get("success", False))

    def shifted(self, plans: np.ndarray) -> np.ndarray:
        """The plans (n, 2N) one control period later: v linear between the nodes, omega piecewise constant
        (sampled at each interval's middle), both held beyond the horizon's end."""
        count, h = self.intervals, self.interval
        speeds = plans[:, :count]
        later = np.concatenate((speeds[:, 1:], speeds[:, -1:]), axis=1)
        share = min(self.dt / h, 1.0)
        middles = np.minimum(((np.arange(count) + 0.5) * h + self.dt) // h, count - 1).astype(int)
        return np.concatenate((speeds + (later - speeds) * share, plans[:, count:][:, middles]), axis=1)

    def problem_parameters(self, obs: np.ndarray, state: np.ndarray, preview: dict[str, np.ndarray] | None) -> np.ndarray:
        """(n, 7 + 4N) each robot's problem parameters (see :func:`build_solver`) from the observation."""
        n, count = obs.shape[0], self.intervals
        cos_th, sin_th = obs[:, Obs.COS_HEADING], obs[:, Obs.SIN_HEADING]
        v0, omega0 = obs[:, Obs.APPLIED_SPEED], obs[:, Obs.APPLIED_TURN_RATE]
        turned = np.arctan2(sin_th * state[:, 0] - cos_th * state[:, 1], cos_th * state[:, 0] + sin_th * state[:, 1])
        omega_s = np.where(state[:, 2] > 0.5, turned / self.dt - omega0, 0.0)  # eq. 23, third row
        measured_x = obs[:, Obs.VELOCITY_ERROR_X] + obs[:, Obs.REF_VELOCITY_X]
        measured_y = obs[:, Obs.VELOCITY_ERROR_Y] + obs[:, Obs.REF_VELOCITY_Y]
        offset = np.stack((measured_x - v0 * cos_th, measured_y - v0 * sin_th), axis=1)  # slip and wind as observed (eq. 23)
        wind = np.repeat(offset[:, None, :], count, axis=1)
        reference = extrapolated_reference(obs, self.preview_times[1:])
        k_t = k_s = np.zeros(n)
        return np.concatenate((obs[:, [Obs.ERROR_X, Obs.ERROR_Y]], np.arctan2(sin_th, cos_th)[:, None], v0[:, None], omega_s[:, None],
                               k_t[:, None], k_s[:, None], np.repeat([self.cost_settings], n, 0), wind.reshape(n, -1),
                               reference.reshape(n, -1)), axis=1)  # fmt: skip


def extrapolated_reference(obs: np.ndarray, times: np.ndarray, substeps: int = 8) -> np.ndarray:
    """(n, len(times), 2) the reference's position at ``times`` [s] from now, relative to its position now, from its
    velocity and acceleration now held as a constant tangential acceleration and turn rate (a circle is exact);
    a reference at rest moves by p_r'' t^2 / 2 (:func:`wmr_baselines.reference_ahead.reference_ahead`)."""
    dx, dy, *_ = reference_ahead(obs, times, substeps)
    return np.stack((dx, dy), axis=-1)


class MPCOracle(MPC):
    """``mpc-oracle``: :class:`MPC` given the true slip ratios, angular slip, wind and reference over the horizon
    (privileged: ``preview`` from :meth:`wmr_gym.vector_env.WMRSlipVectorEnv.privileged_preview`, never the observation)."""

    name = "mpc-oracle"
    privileged = True

    def predict(self, observation: np.ndarray, state: np.ndarray | None = None, episode_start: np.ndarray | None = None,
                deterministic: bool = True, preview: dict[str, np.ndarray] | None = None
                ) -> tuple[np.ndarray, np.ndarray | None]:  # fmt: skip
        """:meth:`Agent.predict` with the privileged ``preview`` of the rows (ValueError without it)."""
        if preview is None:
            raise ValueError("mpc-oracle needs preview=env.privileged_preview(agent.preview_times, rows): it is privileged")
        self._preview = preview
        try:
            return super().predict(observation, state, episode_start, deterministic)
        finally:
            self._preview = None

    def act(self, obs: np.ndarray, state: np.ndarray | None, preview: dict[str, np.ndarray] | None = None):
        return super().act(obs, state, self._preview)

    def problem_parameters(self, obs: np.ndarray, state: np.ndarray, preview: dict[str, np.ndarray] | None) -> np.ndarray:
        n = obs.shape[0]
        parameters = super().problem_parameters(obs, state, None)
        count = self.intervals
        for name in ("omega_s", "k_t", "k_s"):
            parameters[:, SCALARS.index(name)] = preview[name]
        parameters[:, PARAMETERS : PARAMETERS + 2 * count] = preview["wind"].reshape(n, -1)
        parameters[:, PARAMETERS + 2 * count :] = preview["reference"].reshape(n, -1)
        return parameters


__all__ = ["MPC", "Compilation", "MPCOracle", "build_solver", "c_compiler", "compilation", "compilation_of", "extrapolated_reference",
           "interval_pose", "runge_kutta"]
