"""Agents from outside the package: ``NAME=module:attr`` and ``NAME=path/to/file.py:attr`` specs, the
``wmr_gym.agents`` entry points of installed plug-ins, and agent objects handed to the Python API.

What ``attr`` (or an object, or an entry point's target) may be, tried in this order:

=========================== ==========================================================================
target                      becomes
=========================== ==========================================================================
a class                     built for the env: ``env=`` and/or ``dt=`` passed when its signature
                            accepts them, then adapted as below (an ``nn.Module`` class too)
an object with ``predict``  used as it is: stable-baselines3's predictor protocol,
                            ``predict(obs (n, 16), state, episode_start, deterministic) -> (actions (n, 2), state)``
a torch ``nn.Module``       wrapped: float32 observations in, ``torch.no_grad()``, ``eval()`` mode,
                            its output (n, 2) as (v [m/s], omega [rad/s])
a callable of one required  a policy: observation batch (n, 16) float64 -> action batch (n, 2)
positional parameter        (v [m/s], omega [rad/s]); no state
(not named env or dt)
any other callable          a factory, called with ``env=``/``dt=`` when accepted (its required
                            parameters must be among these), its result adapted as above
=========================== ==========================================================================

An agent that carries an ``action_space`` (every stable-baselines3 model does) must declare the env's box of
(v [m/s], omega [rad/s]) or the normalized box [-1, 1]^2 of ``action_scale="normalized"``; the latter's actions are
mapped to (v, omega) as that env maps them (:class:`NormalizedActions`, said in a note), any other box is refused
(:func:`matched_action_space`). Every agent is checked before the first episode (:func:`check_agent`): called once on a batch of two
reset observations of the env, its actions must have shape (2, 2) and be finite numbers. A missing
module or file, a missing attribute, a factory that cannot be built, a wrong output shape or a NaN is
a :class:`~wmr_bench.usage.UsageError` of one line naming the agent and its spec.

A spec is code the user names on the command line (as ``gym.make("pkg:Env-v0")`` and console
scripts do): ``module:attr`` is imported as ``python -m`` would, the current folder first on the
path; ``file.py:attr`` is run as a module of its own, its folder put first on the path (as ``python file.py``
has it, so its sibling modules import). Nothing a data file says is ever imported.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import inspect
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from wmr_baselines import DISTRIBUTION, ENTRY_POINT_GROUP
from wmr_bench.usage import UsageError, did_you_mean, one_line
from wmr_gym.observation import OBS_DIM, checked_observations

BUILD_ARGUMENTS = ("env", "dt")
"""What a class or factory is given when its signature accepts it: the env it will act in, its control period [s]."""
PROBE_ROBOTS = 2
FILE_MODULE_PREFIX = "wmr_user_"
"""The module name of a ``file.py`` spec is this, its stem and a hash of its path (unique per file)."""


def agent_option(text: str) -> tuple[str, str]:
    """``NAME=TARGET`` or ``NAME#SEED=TARGET`` of ``--agent`` (TARGET ``module:attr`` or ``path/to/file.py:attr``; SEED a
    training seed: the runs of one agent, ranked as one entry), split; ArgumentTypeError otherwise."""
    import argparse

    label, separator, target = (part.strip() for part in text.partition("="))
    name, mark, seed = label.partition("#")
    module, colon, attr = target.rpartition(":")
    if not separator or not name or not all(c.isalnum() or c in "-_." for c in name) or not colon or not module or not attr \
            or (mark and not (seed.isascii() and seed.isdigit() and len(seed) <= 12)):  # fmt: skip
        raise argparse.ArgumentTypeError(f"expected NAME=module:attr, NAME=path/to/file.py:attr or NAME#SEED=... (NAME of letters, "
                                         f"digits, '-', '_', '.'; SEED a non-negative integer), got {text!r}")  # fmt: skip
    return (f"{name}#{int(seed)}" if mark else name), target


def is_file_target(module: str) -> bool:
    return module.endswith(".py") or "/" in module or "\\" in module


def load_target(target: str) -> Any:
    """The object ``module:attr`` or ``path/to/file.py:attr`` names (``attr`` may be dotted); UsageError of one line otherwise."""
    module_name, _, attr = target.rpartition(":")
    if is_file_target(module_name):
        module = _module_from_file(Path(module_name))
    else:
        module = _import(module_name)
    value: Any = module
    for part in attr.split("."):
        if not hasattr(value, part):
            public = [key for key in dir(value) if not key.startswith("_")]
            raise UsageError(f"{module_name} has no attribute {attr!r}{did_you_mean(part, public)}")
        value = getattr(value, part)
    return value


def _import(module_name: str) -> Any:
    added = "" not in sys.path and str(Path.cwd()) not in sys.path
    if added:
        sys.path.insert(0, str(Path.cwd()))
    try:
        return importlib.import_module(module_name)
    except ModuleNotFoundError as error:
        if error.name is not None and module_name.startswith(error.name):
            raise UsageError(f"no module {module_name!r} (not installed, and no {module_name.replace('.', '/')}.py here); "
                             f"give a file as path/to/file.py:attr") from None  # fmt: skip
        raise UsageError(f"module {module_name!r} failed to import: {one_line(error)}") from None
    except Exception as error:  # the user's module raised while importing
        raise UsageError(f"module {module_name!r} failed to import: {type(error).__name__}: {one_line(error)}") from None
    finally:
        if added:
            sys.path.remove(str(Path.cwd()))


def _module_from_file(path: Path) -> Any:
    if not path.is_file():
        raise UsageError(f"no file {path}")
    resolved = path.resolve()
    name = f"{FILE_MODULE_PREFIX}{resolved.stem}_{hashlib.sha256(str(resolved).encode()).hexdigest()[:8]}"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, resolved)
    if spec is None or spec.loader is None:
        raise UsageError(f"{path} cannot be loaded as a Python module")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses and pickling look their module up by name
    if str(resolved.parent) not in sys.path:  # its own folder first, as `python file.py` has it: its sibling modules import
        sys.path.insert(0, str(resolved.parent))
    try:
        spec.loader.exec_module(module)
    except Exception as error:  # the user's file raised while running
        del sys.modules[name]
        raise UsageError(f"{path} failed to run: {type(error).__name__}: {one_line(error)}") from None
    return module


def ship_by_value(targets: Any, engine: Any) -> None:
    """Let Ray's workers unpickle agents defined in a ``file.py`` spec: such a module has no importable name there, so
    it is sent by value (``ray.cloudpickle.register_pickle_by_value``). Nothing to do for other engines or targets."""
    from wmr_bench.engine import RayEngine

    if not isinstance(engine, RayEngine):
        return
    import ray.cloudpickle

    for target in targets:
        target = load_target(target) if isinstance(target, str) else target
        module = sys.modules.get(getattr(target, "__module__", None) or type(target).__module__)
        if module is not None and module.__name__.startswith(FILE_MODULE_PREFIX):
            ray.cloudpickle.register_pickle_by_value(module)


def describe(target: Any) -> str:
    """What results.json records of a user agent: its spec, or the module and name of the object (or of its type)."""
    if isinstance(target, str):
        return target
    named = target if inspect.isclass(target) or inspect.isfunction(target) else type(target)
    return f"{named.__module__}:{named.__qualname__}" + ("" if named is target else " object")


def entry_points() -> dict[str, Any]:
    """The ``wmr_gym.agents`` entry points of the installed plug-ins, by name (not loaded). Installed packages register
    agents there as ``name = "package.module:factory"`` (pyproject ``[project.entry-points."wmr_gym.agents"]``); wmr-gym's
    own entries (its learned agents, :func:`wmr_baselines.registered`) are built-in agents, not plug-ins."""
    from importlib.metadata import entry_points as installed

    return {point.name: point for point in installed(group=ENTRY_POINT_GROUP) if not _is_own(point)}


def _is_own(point: Any) -> bool:
    dist = getattr(point, "dist", None)
    name = dist.metadata["Name"] if dist is not None else None
    return isinstance(name, str) and name.replace("_", "-").lower() == DISTRIBUTION


def load_entry_point(name: str) -> Any:
    point = entry_points()[name]
    try:
        return point.load()
    except Exception as error:
        raise UsageError(f"agent {name!r}: entry point {point.value} of {ENTRY_POINT_GROUP} failed to load: "
                         f"{type(error).__name__}: {one_line(error)}") from None  # fmt: skip


def _is_torch_module(value: Any) -> bool:
    torch = sys.modules.get("torch")
    return torch is not None and isinstance(value, torch.nn.Module)


def _signature(value: Callable[..., Any]) -> inspect.Signature | None:
    try:
        return inspect.signature(value)
    except (TypeError, ValueError):  # some builtins have none
        return None


def _required(signature: inspect.Signature) -> list[inspect.Parameter]:
    kinds = (inspect.Parameter.POSITIONAL_ONLY, inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
    return [p for p in signature.parameters.values() if p.kind in kinds and p.default is inspect.Parameter.empty]


def is_policy_function(value: Any) -> bool:
    """A plain callable of one required positional parameter (the observation batch), not named env or dt."""
    signature = _signature(value)
    if signature is None or inspect.isclass(value):
        return False
    required = _required(signature)
    return len(required) == 1 and required[0].kind is not inspect.Parameter.KEYWORD_ONLY and required[0].name not in BUILD_ARGUMENTS


def build(factory: Callable[..., Any], env: Any, dt: float, where: str) -> Any:
    """``factory`` called with the :data:`BUILD_ARGUMENTS` its signature accepts; UsageError if it needs others or raises."""
    signature = _signature(factory)
    accepted = {} if signature is None else signature.parameters
    takes_any = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in accepted.values())
    given = {key: value for key, value in (("env", env), ("dt", dt)) if takes_any or key in accepted}
    if signature is not None:
        missing = [p.name for p in _required(signature) if p.name not in given]
        if missing:
            raise UsageError(f"{where}: cannot build {getattr(factory, '__name__', factory)!r}: it needs {', '.join(missing)}, and only "
                             f"{' and '.join(BUILD_ARGUMENTS)} are given; give a factory or an instance instead")  # fmt: skip
    try:
        return factory(**given)
    except Exception as error:
        raise UsageError(f"{where}: building {getattr(factory, '__name__', factory)!r} raised {type(error).__name__}: "
                         f"{one_line(error)}") from None  # fmt: skip


def adapt(target: Any, env: Any, dt: float, where: str) -> Any:
    """An agent with SB3's ``predict`` from any target of the module docstring's table."""
    if inspect.isclass(target):
        target = build(target, env, dt, where)
    elif callable(target) and not hasattr(target, "predict") and not _is_torch_module(target) and not is_policy_function(target):
        target = build(target, env, dt, where)
    if _is_torch_module(target):
        return TorchPolicy(target)
    if callable(getattr(target, "predict", None)):
        return target
    if callable(target) and is_policy_function(target):
        return FunctionPolicy(target)
    raise UsageError(f"{where}: {type(target).__name__} object is neither an agent with predict(observation, state, episode_start, "
                     f"deterministic), a torch nn.Module, nor a callable from an observation batch to an action batch")  # fmt: skip


def _as_actions(action: Any, n: int) -> np.ndarray:
    action = np.asarray(action, dtype=np.float64)
    if action.shape != (n, 2):
        raise ValueError(f"returned actions of shape {action.shape} for {n} observations; expected ({n}, 2): (v [m/s], omega [rad/s])")
    return action.astype(np.float32)


class FunctionPolicy:
    """A plain callable ``policy(observation (n, 16) float64) -> action (n, 2)`` as an SB3 predictor (no state)."""

    def __init__(self, policy: Callable[[np.ndarray], Any]) -> None:
        self.policy = policy
        self.name = getattr(policy, "__name__", type(policy).__name__)

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, None]:  # fmt: skip
        batch, single = checked_observations(observation)
        action = _as_actions(self.policy(batch), len(batch))
        return (action[0] if single else action), None


class TorchPolicy:
    """A torch ``nn.Module`` (n, 16) -> (n, 2) as an SB3 predictor: float32 in, no grad, eval mode, no state."""

    def __init__(self, module: Any) -> None:
        self.module = module.eval()
        self.name = type(module).__name__

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, None]:  # fmt: skip
        import torch

        batch, single = checked_observations(observation)
        parameter = next(self.module.parameters(), None)
        device = parameter.device if parameter is not None else "cpu"
        with torch.no_grad():
            output = self.module(torch.as_tensor(batch, dtype=torch.float32, device=device))
        action = _as_actions(output.detach().cpu().numpy() if isinstance(output, torch.Tensor) else output, len(batch))
        return (action[0] if single else action), None


class NormalizedActions:
    """An agent acting in the normalized box [-1, 1]^2 as one acting in (v [m/s], omega [rad/s]): its actions through
    :func:`wmr_gym.actions.to_physical` with the env's ``scale`` (max speed, max turn rate), as ``action_scale="normalized"``
    maps them; every other attribute is the agent's."""

    def __init__(self, agent: Any, scale: np.ndarray) -> None:
        self.agent, self.scale = agent, np.asarray(scale, dtype=np.float32)

    def __getattr__(self, name: str) -> Any:
        if name in ("agent", "scale"):  # not yet set (unpickling): no recursion
            raise AttributeError(name)
        return getattr(self.agent, name)

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:  # fmt: skip
        from wmr_gym.actions import to_physical

        action, state = self.agent.predict(observation, state=state, episode_start=episode_start, deterministic=deterministic)
        return to_physical(np.asarray(action, dtype=np.float32), self.scale), state


def matched_action_space(agent: Any, box: Any, where: str) -> Any:
    """``agent`` as it is when it declares no ``action_space`` or the env's ``box``; :class:`NormalizedActions` of it when
    it declares [-1, 1]^2; UsageError naming the fix for any other space."""
    space = getattr(agent, "action_space", None)
    if space is None:
        return agent
    low, high = (np.asarray(getattr(space, bound, np.nan), dtype=np.float64) for bound in ("low", "high"))
    if getattr(space, "shape", None) != (2,) or low.shape != (2,) or high.shape != (2,):
        raise UsageError(f"{where}: its action_space {space} is not a box of 2 actions; the env takes (v [m/s], omega [rad/s])")
    if np.allclose(low, box.low) and np.allclose(high, box.high):
        return agent
    if (low == -1.0).all() and (high == 1.0).all():
        print(f"note: {where} acts in the normalized box [-1, 1]^2 (its action_space): its actions are mapped to (v, omega) "
              "as action_scale='normalized' maps them", file=sys.stderr)  # fmt: skip
        return NormalizedActions(agent, box.high)
    raise UsageError(f"{where}: its action_space [{low[0]:g}, {high[0]:g}] x [{low[1]:g}, {high[1]:g}] is neither the env's "
                     f"(v [m/s], omega [rad/s]) box [{box.low[0]:g}, {box.high[0]:g}] x [{box.low[1]:g}, {box.high[1]:g}] nor the "
                     "normalized [-1, 1]^2; rescale its actions to (v, omega) in a wrapper with predict")  # fmt: skip


def probe_observations(env_id: str) -> np.ndarray:
    """(PROBE_ROBOTS, 16): the reset observations of the env's random scenario, seeds 0 and 1 (training seeds, never evaluation ones)."""
    import gymnasium

    env = gymnasium.make_vec(env_id, num_envs=PROBE_ROBOTS, vectorization_mode="vector_entry_point", scenario="random")
    observation, _ = env.reset(seed=list(range(PROBE_ROBOTS)))
    env.close()
    return observation


def check_agent(agent: Any, env_id: str, where: str) -> None:
    """UsageError (one line) unless ``agent.predict`` on :func:`probe_observations` returns finite actions of shape (2, 2)."""
    observation = probe_observations(env_id)
    try:
        result = agent.predict(observation, state=None, episode_start=np.ones(len(observation), dtype=bool), deterministic=True)
    except Exception as error:
        raise UsageError(f"{where}: predict on a ({len(observation)}, {OBS_DIM}) observation batch raised {type(error).__name__}: "
                         f"{one_line(error)}") from None  # fmt: skip
    if not (isinstance(result, tuple) and len(result) == 2):
        raise UsageError(f"{where}: predict must return (actions, state) as stable-baselines3 does, got {type(result).__name__}")
    try:
        action = np.asarray(result[0], dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise UsageError(f"{where}: predict returned actions that are not numbers ({one_line(error)})") from None
    if action.shape != (len(observation), 2):
        raise UsageError(f"{where}: predict returned actions of shape {action.shape} for {len(observation)} observations; "
                         f"expected ({len(observation)}, 2): (v [m/s], omega [rad/s])")  # fmt: skip
    if not np.isfinite(action).all():
        raise UsageError(f"{where}: predict returned a NaN or infinite action on the env's reset observations")


def user_agent(name: str, target: Any, dt: float, env_id: str, source: str | None = None) -> Any:
    """The checked agent ``name`` from a spec string (``module:attr``, ``file.py:attr``) or any object of the module
    docstring's table; ``source`` names where it came from in messages (default: the spec or the object's type)."""
    import gymnasium

    if isinstance(target, str):
        where = f"agent {name!r} ({source or target})"
        target = load_target(target) if ":" in target else _not_a_spec(name, target)
    else:
        where = f"agent {name!r} ({source or type(target).__name__})"
    env = gymnasium.make(env_id)
    try:
        agent = matched_action_space(adapt(target, env, dt, where), env.action_space, where)
    finally:
        env.close()
    check_agent(agent, env_id, where)
    return agent


def _not_a_spec(name: str, target: str) -> Any:
    raise UsageError(f"agent {name!r}: {target!r} is not module:attr or path/to/file.py:attr")
