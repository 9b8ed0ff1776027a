"""``wmr train --backend sbx``: SAC, TD3, TQC and CrossQ trained by SBX (the JAX port of stable-baselines3, ``pip install
'wmr-gym[sbx]'``), stored in the format of torch's (:mod:`wmr_train.model_store`), so that torch alone runs the model.

SBX is built on SB3: its algorithm takes SB3's vec env, ``ReplayBuffer``, logger and callbacks, so ``wmr train`` runs
it as it runs SB3's. Its networks are flax modules, so a stored model holds them twice, as data:

- ``policy.pt``: the ``state_dict`` of the SB3 torch ``SACPolicy``, ``TD3Policy``, or sb3-contrib's ``TQCPolicy`` or
  ``CrossQPolicy``, of the same network holding SBX's weights (:func:`torch_policy`): a flax ``Dense`` kernel is (in,
  out), the transpose of a torch ``Linear`` weight. SBX's SAC and TQC actor is SB3's (hidden ``Dense`` + ReLU layers,
  then a mean and a log-std head, the action tanh(mean) when deterministic), its TD3 actor SB3's too (``Dense`` + ReLU
  layers, tanh after the last; its target to ``actor_target``), and its critic ensemble one vmapped ``Dense`` stack
  whose kernels carry the critic index first, critic k being SB3's ``qf<k>`` (TQC's two critics, of ``n_quantiles``
  outputs each, are apart); the targets go to ``critic_target`` alike. SBX's CrossQ networks are sb3-contrib's: a
  batch renormalization before the first layer and after each hidden ReLU (``BatchRenorm_i``, its scale and bias
  parameters, its running mean and variance in ``batch_stats``; both normalize at evaluation by (x - mean) /
  sqrt(var + 0.001)), no targets. Only the networks this conversion is exact for are trained (:func:`algorithm`
  refuses the other options, naming them).
- ``sbx_state.npz``: what SBX resumes from (:func:`state_arrays`): every leaf of its training state (the actor's and the
  critics' parameters, their targets, their optax states, SAC's and TQC's entropy coefficient and its optimizer, the PRNG
  keys) as an array named by its pytree path; :func:`load_state` puts them back into a model built from the same YAML.

Nothing of JAX is imported until an SBX model is built or stored: ``import wmr_train`` and the agents need torch only.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from wmr_train.card import ModelFileError

BACKENDS = ("torch", "sbx")
"""``wmr train --backend`` (and ``wmr tune-learner``'s): stable-baselines3's torch algorithms, or SBX's."""
ALGORITHMS = {"sac": "SAC", "td3": "TD3", "tqc": "TQC", "crossq": "CrossQ"}
"""``--algo`` -> SBX's class, for the algorithms ``--backend sbx`` trains."""
CONVERTED_POLICY_KWARGS = {"sac": ("net_arch", "n_critics"), "td3": ("net_arch", "n_critics"),
                           "tqc": ("net_arch", "n_critics", "n_quantiles"), "crossq": ("net_arch", "n_critics")}  # fmt: skip
"""Each algorithm's ``policy_kwargs`` whose SBX networks :func:`torch_policy` converts exactly (SBX's defaults for the
rest: ReLU, no layer norm, no dropout, its MLP actor and critics; SBX's TQC has two critics, whatever ``n_critics``;
CrossQ's batch renormalization at SBX's momentum 0.99, which is sb3-contrib's ``batch_norm_momentum`` 0.01, as the
two count it the other way round)."""
ONE_THREAD_FLAGS = "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"
"""XLA_FLAGS that keep XLA's CPU computations on one thread, as ``torch.set_num_threads(1)`` does torch's."""
LIBRARIES = ("sbx", "jax", "flax", "optax")
"""The libraries of an SBX run, which its card records besides torch's (:func:`wmr_train.card.library_versions`)."""


def algorithm(algo: str, algorithm_kwargs: dict[str, Any], threads: int = 1) -> type:
    """SBX's class of ``--algo algo`` for the YAML's ``algorithm_kwargs``; ValueError naming ``--backend`` when SBX does not
    train ``algo`` here, is not installed, or would build a network :func:`torch_policy` cannot convert exactly.

    ``threads`` is ``--threads``: at 1, :data:`ONE_THREAD_FLAGS` join ``XLA_FLAGS`` (unless it sets the multi-threaded
    Eigen flag itself) before SBX is imported, since XLA reads them once, when its CPU backend starts; two seeds side by
    side on two cores then do not contend. More threads leave XLA its default (every core)."""
    if algo not in ALGORITHMS:
        raise ValueError(f"--backend sbx trains --algo {', '.join(ALGORITHMS)}, not {algo}; use --backend torch")
    policy_kwargs = algorithm_kwargs.get("policy_kwargs") or {}
    options = sorted(set(policy_kwargs) - set(CONVERTED_POLICY_KWARGS[algo]))
    for unsupported in ("param_resets", "use_sde"):  # SBX does not store its reset counter; a gSDE actor is not converted
        if algorithm_kwargs.get(unsupported):
            options.insert(0, unsupported)
    if options:
        raise ValueError(f"--backend sbx stores SBX's networks as SB3's and converts only {', '.join(CONVERTED_POLICY_KWARGS[algo])} "
                         f"of policy_kwargs exactly, not {options[0]}; use --backend torch")  # fmt: skip
    if algo == "tqc" and policy_kwargs.get("n_critics", 2) != 2:
        raise ValueError(f"--backend sbx: SBX's TQC has 2 critics, not policy_kwargs n_critics {policy_kwargs['n_critics']}; "
                         f"use --backend torch")  # fmt: skip
    flags = os.environ.get("XLA_FLAGS", "")
    if threads == 1 and "xla_cpu_multi_thread_eigen" not in flags:
        os.environ["XLA_FLAGS"] = f"{flags} {ONE_THREAD_FLAGS}".strip()
    try:
        import sbx
    except ImportError:
        raise ValueError("--backend sbx needs SBX, which is not installed (pip install 'wmr-gym[sbx]')") from None
    return getattr(sbx, ALGORITHMS[algo])


def is_sbx(model: Any) -> bool:
    """Whether ``model`` is an SBX algorithm (its networks flax modules, stored by :func:`torch_policy` and :func:`state_arrays`)."""
    return type(model).__module__.partition(".")[0] == "sbx"


def torch_policy(model: Any) -> Any:
    """The SB3 torch policy (``SACPolicy``, ``TD3Policy``, sb3-contrib's ``TQCPolicy`` or ``CrossQPolicy``) of ``model``'s
    (an SBX SAC, TD3, TQC or CrossQ) network holding its weights: actor (and a TD3's actor target), critics and their
    targets (CrossQ has none), CrossQ's batch renormalization statistics."""
    import torch
    from sb3_contrib.crossq.policies import CrossQPolicy
    from sb3_contrib.tqc.policies import TQCPolicy
    from stable_baselines3.sac.policies import SACPolicy
    from stable_baselines3.td3.policies import TD3Policy

    sbx_policy, actor = model.policy, model.policy.actor_state
    net_arch = {"pi": list(sbx_policy.net_arch_pi), "qf": list(sbx_policy.net_arch_qf)}
    policy_class = {"SAC": SACPolicy, "TD3": TD3Policy, "TQC": TQCPolicy, "CrossQ": CrossQPolicy}[type(model).__name__]
    quantiles = {"n_quantiles": sbx_policy.n_quantiles} if policy_class is TQCPolicy else {}
    policy = policy_class(model.observation_space, model.action_space, lambda _: 0.0, net_arch=net_arch, n_critics=sbx_policy.n_critics,
                          **quantiles)  # fmt: skip
    if policy_class is CrossQPolicy:  # batch renormalizations, no targets
        state = _crossq_state(sbx_policy)
    else:
        if policy_class is TD3Policy:  # one MLP, tanh after its last layer
            state = {**_mlp("actor.mu", _dense_layers(actor.params["params"])),
                     **_mlp("actor_target.mu", _dense_layers(actor.target_params["params"]))}
        else:  # hidden layers, then the mean and log-std heads
            *hidden, mean, log_std = _dense_layers(actor.params["params"])
            state = {**_mlp("actor.latent_pi", hidden), **_linear("actor.mu", *mean), **_linear("actor.log_std", *log_std)}
        for prefix, field in (("critic", "params"), ("critic_target", "target_params")):
            for k, layers in enumerate(_critics(sbx_policy, field)):
                state.update(_mlp(f"{prefix}.qf{k}", layers))
    policy.load_state_dict({name: torch.tensor(array) for name, array in state.items()})
    policy.set_training_mode(False)
    return policy


def _crossq_state(sbx_policy: Any) -> dict[str, np.ndarray]:
    """sb3-contrib's ``CrossQPolicy`` entries of an SBX CrossQ policy: the actor's ``latent_pi`` and heads, each critic
    ``qf<k>`` (SBX's vmapped critics, the critic index first in every array)."""
    actor = sbx_policy.actor_state
    state, (mean, log_std) = _renormalized_mlp("actor.latent_pi", actor.params, actor.batch_stats, heads=2)
    state.update({**_linear("actor.mu", *mean), **_linear("actor.log_std", *log_std)})
    (params,) = sbx_policy.qf_state.params.values()  # a BatchNormTrainState's params hold the layers themselves
    (stats,) = sbx_policy.qf_state.batch_stats.values()
    for k in range(sbx_policy.n_critics):
        params_k, stats_k = ({name: {key: np.asarray(array)[k] for key, array in layer.items()} for name, layer in tree.items()}
                             for tree in (params, stats))  # fmt: skip
        hidden, (output,) = _renormalized_mlp(f"critic.qf{k}", params_k, stats_k, heads=1)
        state.update({**hidden, **_linear(f"critic.qf{k}.{3 * len(stats_k) - 2}", *output)})  # after the last renormalization
    return state


Layers = list[tuple[np.ndarray, np.ndarray]]
"""A network's Dense layers in order, each (kernel, bias)."""


def _renormalized_mlp(prefix: str, params: Any, stats: Any, heads: int) -> tuple[dict[str, np.ndarray], Layers]:
    """sb3-contrib's CrossQ ``nn.Sequential`` (``BatchRenorm1d`` i at index 3 i, ``Linear`` i at 3 i + 1, ReLU between)
    of a flax module of ``BatchRenorm_0..h`` (``params`` their scale and bias, ``stats`` their running statistics) and
    ``Dense_0..h-1``, h the hidden layers; and the ``heads`` Dense layers after them, as (kernel, bias)."""
    renorms = [f"BatchRenorm_{i}" for i in range(len(stats))]
    if sorted(stats) != sorted(renorms) or not set(renorms) <= set(params):
        raise ValueError(f"SBX's CrossQ network holds the batch statistics of {sorted(stats)}; it has no exact sb3-contrib form")
    layers = _dense_layers({name: layer for name, layer in params.items() if name not in renorms})
    if len(layers) != len(renorms) - 1 + heads:
        raise ValueError(f"SBX's CrossQ network holds {len(layers)} Dense layers and {len(renorms)} batch renormalizations; it has "
                         f"no exact sb3-contrib form")  # fmt: skip
    state = {}
    for i, name in enumerate(renorms):
        renorm, statistics, at = params[name], stats[name], f"{prefix}.{3 * i}"
        state.update({f"{at}.scale": np.asarray(renorm["scale"]), f"{at}.bias": np.asarray(renorm["bias"]),
                      f"{at}.ra_mean": np.asarray(statistics["mean"]), f"{at}.ra_var": np.asarray(statistics["var"]),
                      f"{at}.steps": np.asarray(statistics["steps"], dtype=np.int64)})  # fmt: skip
    for i, layer in enumerate(layers[: len(renorms) - 1]):
        state.update(_linear(f"{prefix}.{3 * i + 1}", *layer))
    return state, layers[len(renorms) - 1 :]


def _critics(sbx_policy: Any, field: str) -> list[Layers]:
    """Each critic's (kernel, bias) layers of ``field`` (``params`` or ``target_params``): SAC's and TD3's ensemble is one
    vmapped ContinuousCritic (each kernel with the critic index first), TQC's two ContinuousCritic apart."""
    if hasattr(sbx_policy, "qf1_state"):
        return [_dense_layers(getattr(state, field)["params"]) for state in (sbx_policy.qf1_state, sbx_policy.qf2_state)]
    (ensemble,) = getattr(sbx_policy.qf_state, field)["params"].values()
    layers = _dense_layers(ensemble)
    return [[(kernel[k], bias[k]) for kernel, bias in layers] for k in range(sbx_policy.n_critics)]


def _dense_layers(params: Any) -> Layers:
    """The (kernel, bias) of a flax module's ``Dense_0``, ``Dense_1``, ... in order; nothing else may be there."""
    names = [f"Dense_{i}" for i in range(len(params))]
    if sorted(params) != sorted(names):
        raise ValueError(f"SBX's network holds {sorted(params)}, not only Dense layers; it has no exact SB3 form")
    return [(np.asarray(params[name]["kernel"]), np.asarray(params[name]["bias"])) for name in names]


def _linear(name: str, kernel: np.ndarray, bias: np.ndarray) -> dict[str, np.ndarray]:
    """A torch ``Linear``'s ``state_dict`` entries from a flax ``Dense``'s (in, out) kernel and its bias."""
    return {f"{name}.weight": np.ascontiguousarray(kernel.T), f"{name}.bias": np.array(bias)}


def _mlp(prefix: str, layers: Layers) -> dict[str, np.ndarray]:
    """The entries of an SB3 MLP (``nn.Sequential`` of Linear and activation: the Linear layers at the even indices)."""
    return {name: array for index, layer in enumerate(layers) for name, array in _linear(f"{prefix}.{2 * index}", *layer).items()}


STATE = (("actor", "policy", "actor_state"), ("critic", "policy", "qf_state"), ("critic1", "policy", "qf1_state"),
         ("critic2", "policy", "qf2_state"), ("ent_coef", "model", "ent_coef_state"), ("key", "model", "key"),
         ("policy_key", "policy", "key"), ("noise_key", "policy", "noise_key"))  # fmt: skip
"""An SBX model's training state: (its name in ``sbx_state.npz``, the object holding it, its attribute there), for those of
the attributes the model has (TQC's two critics apart, TD3 without an entropy coefficient)."""


def _training_state(model: Any) -> dict[str, Any]:
    """An SBX model's training state (:data:`STATE`) as one pytree (its ``TrainState`` objects keep their functions as
    static fields)."""
    owners = {"model": model, "policy": model.policy}
    return {name: getattr(owners[owner], attribute) for name, owner, attribute in STATE if hasattr(owners[owner], attribute)}


def _path_name(path: tuple[Any, ...]) -> str:
    """A pytree path as ``actor/opt_state/inner_state/0/mu/params/Dense_0/kernel``."""
    return "/".join(str(getattr(entry, "key", getattr(entry, "name", getattr(entry, "idx", entry)))) for entry in path)


def state_arrays(model: Any) -> dict[str, np.ndarray]:
    """Every leaf of ``model``'s (an SBX algorithm's) training state as a numpy array, named by its pytree path."""
    import jax

    return {_path_name(path): np.asarray(leaf) for path, leaf in jax.tree_util.tree_leaves_with_path(_training_state(model))}


def load_state(model: Any, arrays: dict[str, np.ndarray]) -> None:
    """Put :func:`state_arrays`' ``arrays`` back into ``model`` (an SBX algorithm built with the same network and optimizers);
    ModelFileError naming the first leaf that is missing, extra or of another shape."""
    import jax
    import jax.numpy as jnp

    leaves, treedef = jax.tree_util.tree_flatten_with_path(_training_state(model))
    names = [_path_name(path) for path, _ in leaves]
    unexpected = sorted(set(arrays) - set(names))
    if unexpected:
        raise ModelFileError(f"the stored SBX state holds {unexpected[0]!r}, which this run's {type(model).__name__} has not")
    restored = []
    for name, (_, leaf) in zip(names, leaves, strict=True):
        if name not in arrays or arrays[name].shape != np.shape(leaf):
            found = "nothing" if name not in arrays else f"shape {arrays[name].shape}"
            raise ModelFileError(f"the stored SBX state's {name} ({found}) does not fit this run's (shape {np.shape(leaf)})")
        restored.append(jnp.asarray(arrays[name], dtype=jnp.asarray(leaf).dtype))
    state = jax.tree_util.tree_unflatten(treedef, restored)
    owners = {"model": model, "policy": model.policy}
    for name, owner, attribute in STATE:
        if name in state:
            setattr(owners[owner], attribute, state[name])
