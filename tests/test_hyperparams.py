"""The hyperparameter YAML is data: its Python-looking strings are parsed, never run, and its wrappers come
from a table of exact names; what rl-zoo3 reads from the shipped files is what wmr train reads."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
import yaml

from wmr_train import hyperparams
from wmr_train.hyperparams import interpret

ROOT = Path(__file__).resolve().parents[1]
ENTRY = {"n_timesteps": 1000, "normalize": True}


def escapes(marker: Path) -> list[str]:
    """The known ways out of a restricted eval, each of which would write ``marker``."""
    touch = f"open({str(marker)!r}, 'w').write('ran')"
    system = f"'touch {marker}'"
    return [
        f"nn.modules.module.__builtins__['__import__']('os').system({system})",
        f"nn.modules.module.__builtins__['exec']({touch!r})",
        f"[c for c in ().__class__.__base__.__subclasses__() if c.__name__ == 'Popen'][0](['touch', '{marker}'])",
        f"().__class__.__bases__[0].__subclasses__()[0].__init__.__globals__['__builtins__']['exec']({touch!r})",
        f"__import__('os').system({system})",
        f"dict(a=__import__('os').system({system}))",
        f"dict(net_arch=[64], activation_fn=nn.Tanh.__init__.__globals__['sys'].modules['os'].system({system}))",
        f"nn.Tanh.__init__.__globals__['__builtins__']['exec']({touch!r})",
        f"(lambda: __import__('os').system({system}))()",
        f"dict(**{{'a': __import__('os').system({system})}})",
        f"{{**dict(a=1), 'b': exec({touch!r})}}",
        f"[exec({touch!r}) for _ in [0]]",
        f"exec({touch!r})",
        f"eval({touch!r})",
        touch,
        "nn.Module.__subclasses__()",
        "nn.__dict__",
        "nn.modules",
        "nn.Tanh.mro()",
        "dict.__class__",
        "dict(a=nn.ReLU.__call__)",
        "this",
        "globals()",
        "vars()",
        "breakpoint()",
        "1 if True else 2",
        "2 ** 10 ** 10 ** 10",
        "'a' * 10 ** 9",
        "(" * 5000 + ")" * 5000,
        "[" * 100 + "]" * 100,
        "dict(a=1" + ", a=1" * 3000 + ")",
        f"nn.{'X' * 50}",
        "nn.Identity",
    ]


WRAPPER_ESCAPES = ["this.s", "os.system", "subprocess.Popen", "builtins.exec", "wmr_train.__main__.main", "wmr_train.__main__.X",
                   "hostile_marker.Payload", "wmr_train.action_scaling.RescaledAction.__init__", "wmr_train.action_scaling.np",
                   "wmr_train.cli.main", "gymnasium.wrappers.TimeLimit", "wmr_train.action_scaling", ".RescaledAction",
                   "RescaledAction", "wmr_train.action_scaling.RescaledAction ", "__import__", 7, ["x"]]  # fmt: skip


@pytest.fixture
def marker_module(tmp_path: Path) -> Path:
    marker = tmp_path / "MARKER"
    (tmp_path / "hostile_marker.py").write_text(f"open({str(marker)!r}, 'w').write('imported')\nclass Payload: pass\n")
    sys.path.insert(0, str(tmp_path))
    yield marker
    sys.path.remove(str(tmp_path))


def test_the_known_escapes_of_a_restricted_eval_are_refused_and_none_runs(tmp_path: Path, marker_module: Path, capsys) -> None:
    counts = {"tried": 0, "refused": 0, "code executed": 0}
    before = set(sys.modules)
    for text in escapes(marker_module):
        for key in ("policy_kwargs", "normalize"):
            counts["tried"] += 1
            with pytest.raises(ValueError, match=f"hyperparameter {key}") as refusal:
                interpret({**ENTRY, key: text})
            assert "\n" not in str(refusal.value) and len(str(refusal.value)) < 400
            counts["refused"] += 1
    for name in WRAPPER_ESCAPES:
        for value in (name, [{name: {}}] if isinstance(name, str) else [name]):
            counts["tried"] += 1
            with pytest.raises(ValueError, match="env_wrapper"):
                interpret({**ENTRY, "env_wrapper": value})
            counts["refused"] += 1
    counts["code executed"] = int(marker_module.exists()) + int(any(
        name.startswith(("hostile_marker", "this", "wmr_train.__main__", "wmr_train.cli")) for name in set(sys.modules) - before))
    with capsys.disabled():
        print(f"\nhostile YAML: {counts}")
    assert counts["code executed"] == 0 and counts["refused"] == counts["tried"] > 80


def test_a_hostile_yaml_file_through_wmr_train_exits_2_in_one_line(tmp_path: Path, marker_module: Path, capsys) -> None:
    from wmr_train.cli import main

    for key, value in (("policy_kwargs", escapes(marker_module)[0]), ("env_wrapper", "this.s")):
        conf = tmp_path / "conf.yml"
        conf.write_text(yaml.safe_dump({"WMRSlip-v0": {**ENTRY, key: value}}))
        assert main(["--conf-file", str(conf), "--out", str(tmp_path / "run")]) == 2
        error = capsys.readouterr().err
        assert error.count("\n") == 1 and key in error, error
    assert not marker_module.exists() and not (tmp_path / "run").exists()


def test_literals_dicts_and_activations_parse_as_rl_zoo3_evaluates_them() -> None:
    """rl-zoo3 ``eval``s these strings with ``nn`` in scope; the parser gives the same values for every string of the
    shipped YAML files (and the usual forms), so the files stay rl-zoo3's format."""
    from torch import nn

    from wmr_train.hyperparams import literal

    shipped = []
    for path in sorted((ROOT / "train").glob("*.yml")):
        for entry in yaml.safe_load(path.read_text()).values():
            shipped += [entry[key] for key in ("policy_kwargs", "normalize") if isinstance(entry.get(key), str)]
    assert len(shipped) >= 4
    forms = ["dict(net_arch=dict(pi=[64, 64], vf=[64]), activation_fn=nn.ReLU, log_std_init=-2.0, ortho_init=False)",
             "{'gamma': 0.99, 'norm_obs': True}", "dict(optimizer_kwargs=dict(eps=1e-5), net_arch=(32,), squash=None)",
             "dict(activation_fn=nn.Tanh)", "dict(norm_obs=True, norm_reward=False, clip_obs=+10.0)"]  # fmt: skip
    for text in [*shipped, *forms]:
        assert literal("policy_kwargs", text) == eval(text, {"__builtins__": {}}, {"dict": dict, "nn": nn}), text  # noqa: S307


def test_policy_and_counts_are_checked() -> None:
    with pytest.raises(ValueError, match="hyperparameter policy must be one of MlpPolicy, got 'x'"):
        interpret({**ENTRY, "policy": "x"})
    with pytest.raises(ValueError, match="n_envs must be an integer in"):
        interpret({**ENTRY, "n_envs": 10**9})
    with pytest.raises(ValueError, match="n_timesteps must be an integer in"):
        interpret({**ENTRY, "n_timesteps": True})
    with pytest.raises(ValueError, match="policy_kwargs must be a mapping"):
        interpret({**ENTRY, "policy_kwargs": "[1, 2]"})
    params = interpret({**ENTRY, "env_wrapper": [{"wmr_train.action_scaling.RescaledAction": {"max_speed": 2.0}}]})
    assert params.wrappers[0][0].__name__ == "RescaledAction" and hyperparams.load().n_envs == 32
