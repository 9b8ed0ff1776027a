"""Hostile model directories: mutated cards and statistics are refused or load the very same policy, and loading
one never imports a module it names nor runs code (a marker module would write a file when imported).

Two attackers: one edits a card and leaves its digest (``card.sha256``) as it was (a silent change), one
controls the whole directory and writes the digest of its edit too. Either way every outcome is a refusal
(a one-line ModelFileError / ValueError) or a policy whose actions equal the shipped one's bit for bit.
"""

from __future__ import annotations

import ast
import copy
import json
import os
import pkgutil
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

from wmr_train.agent import SHIPPED_MODEL, LearnedAgent
from wmr_train.model_store import CARD, NORMALIZATION, sha256

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = {"wmr_gym": ROOT / "wmr_gym", "wmr_files": ROOT / "wmr_files", "wmr_bench": ROOT / "wmr_bench", "wmr_cli": ROOT / "wmr_cli",
            "wmr_baselines": ROOT / "baselines", "wmr_train": ROOT / "train"}
CLASS_SLOTS = (("class",), ("arguments", "activation_fn", "class"), ("arguments", "optimizer_class", "class"),
               ("arguments", "features_extractor_class", "class"))  # fmt: skip
OUTCOMES = {"tried": 0, "refused": 0, "identical": 0, "code executed": 0}
CARD_DIGEST = "card.sha256"
"""The card's digest beside it (sha256sum format), written here as any tool would."""


def digest_line(card: Path) -> str:
    return f"{sha256(card)}  card.json\n"


def project_names() -> list[str]:
    """Every module of the six packages and every top-level name in each (read from the source, nothing imported)."""
    names = []
    for package, folder in PACKAGES.items():
        for module in pkgutil.iter_modules([str(folder)]):
            qualified = f"{package}.{module.name}"
            names.append(qualified)
            tree = ast.parse((folder / f"{module.name}.py").read_text())
            for node in tree.body:
                if isinstance(node, (ast.ClassDef, ast.FunctionDef)):
                    names.append(f"{qualified}.{node.name}")
                elif isinstance(node, ast.Assign):
                    names += [f"{qualified}.{target.id}" for target in node.targets if isinstance(target, ast.Name)]
        names.append(f"{package}.__main__.main")
    names += ["wmr_train.__main__.X", "builtins.eval", "os.system", "subprocess.Popen", "this.s", "hostile_marker.Payload",
              "torch.nn.modules.activation.Tanh.__init__", "torch.nn.modules.linear.Identity"]  # fmt: skip
    return sorted(set(names))


@pytest.fixture(scope="module")
def marker_module(tmp_path_factory) -> Path:
    """A module ``hostile_marker`` on sys.path whose import writes a marker file: a card naming it must not import it."""
    folder = tmp_path_factory.mktemp("hostile")
    marker = folder / "MARKER"
    (folder / "hostile_marker.py").write_text(f"open({str(marker)!r}, 'w').write('imported')\nclass Payload: pass\n")
    sys.path.insert(0, str(folder))
    yield marker
    sys.path.remove(str(folder))


@pytest.fixture(scope="module")
def reference():
    """The shipped policy's actions on a fixed batch of observations."""
    observations = np.random.default_rng(0).normal(size=(64, 16))
    observations[:, 4:6] = np.clip(observations[:, 4:6], -1, 1)
    return observations, LearnedAgent(SHIPPED_MODEL).predict(observations)[0]


def seal(model: Path) -> None:
    (model / CARD_DIGEST).write_text(digest_line(model / CARD))


def attempt(model: Path, reference, marker: Path) -> str:
    """Load ``model``: 'refused' or 'identical'; fails the test on anything else."""
    observations, actions = reference
    before = set(sys.modules)
    OUTCOMES["tried"] += 1
    try:
        agent = LearnedAgent(model)
        outcome = "identical" if np.array_equal(agent.predict(observations)[0], actions) else "different"
    except ValueError as error:  # ModelFileError is one
        assert "\n" not in str(error) and len(str(error)) < 600, str(error)
        outcome = "refused"
    imported = {name for name in set(sys.modules) - before if name.startswith(("wmr_", "hostile_marker", "this"))}
    executed = marker.exists() or "wmr_train.__main__" in sys.modules or "hostile_marker" in sys.modules or bool(imported)
    OUTCOMES["code executed"] += int(executed)
    assert not executed, (model, imported)
    assert outcome != "different", f"{model}: a mutated model loaded a different policy"
    OUTCOMES[outcome] += 1
    return outcome


def copy_model(tmp_path: Path, name: str) -> Path:
    model = tmp_path / name
    shutil.copytree(SHIPPED_MODEL, model)
    return model


def set_path(document: dict, path: tuple, value) -> None:
    for key in path[:-1]:
        document = document[key]
    document[path[-1]] = value


def leaves(document, prefix=()):
    """Every (path, value) of a JSON document's scalars and containers, depth first."""
    yield prefix, document
    if isinstance(document, dict):
        for key, value in document.items():
            yield from leaves(value, (*prefix, key))
    elif isinstance(document, list):
        for index, value in enumerate(document):
            yield from leaves(value, (*prefix, index))


REPLACEMENTS = ("x", "", 0, -1, 1e308, 2**70, True, False, None, [], {}, [1, "a"], {"class": "os.system"}, "nan", "Infinity",
                {"space": "Box", "shape": [16], "dtype": "object", "low": [0], "high": [1]})  # fmt: skip


def test_class_names_of_every_project_module_are_refused_without_an_import(tmp_path: Path, marker_module: Path, reference) -> None:
    card = json.loads((SHIPPED_MODEL / CARD).read_text())
    model = copy_model(tmp_path, "m")
    names = project_names()
    assert len(names) > 300
    for index, name in enumerate(names):
        edited = copy.deepcopy(card)
        set_path(edited["policy"], CLASS_SLOTS[index % len(CLASS_SLOTS)], name)
        (model / CARD).write_text(json.dumps(edited))
        seal(model)
        assert attempt(model, reference, marker_module) == "refused", name
    assert not marker_module.exists()


def test_random_card_edits_are_refused_or_change_nothing(tmp_path: Path, marker_module: Path, reference) -> None:
    """Edits left unsealed are all refused; sealed (the attacker rewrote the digest), each is refused or loads the same policy
    (an edit of what the policy does not use: the creation date, the command)."""
    rng = np.random.default_rng(23)
    card = json.loads((SHIPPED_MODEL / CARD).read_text())
    paths = [path for path, _ in leaves(card) if path]
    model = copy_model(tmp_path, "m")
    semantic = ("policy", "action_map", "files", "format", "algorithm", "fingerprint", "env_kwargs", "hyperparameters")
    outcomes = {"unsealed": set(), "sealed": set()}
    for trial in range(160):
        edited = copy.deepcopy(card)
        path = paths[rng.integers(len(paths))]
        set_path(edited, path, REPLACEMENTS[rng.integers(len(REPLACEMENTS))])
        if edited == card:
            continue
        (model / CARD).write_text(json.dumps(edited, indent=2) + "\n")
        sealed = trial % 2 == 1 and path[0] not in semantic  # metadata edits, sealed: the policy must be the same
        if sealed:
            seal(model)
        else:
            shutil.copyfile(SHIPPED_MODEL / CARD_DIGEST, model / CARD_DIGEST)
        outcome = attempt(model, reference, marker_module)
        outcomes["sealed" if sealed else "unsealed"].add(outcome)
    assert outcomes["unsealed"] == {"refused"}  # a silent change of the card never loads
    assert outcomes["sealed"] <= {"refused", "identical"}


def _statistics_variants(statistics: dict) -> list[str]:
    """Normalization files an attacker may write: mistyped or non-finite numbers, strings, duplicate keys, deep nesting."""
    text = json.dumps(statistics)
    variants = [
        json.dumps({**statistics, "norm_obs": "false"}),
        json.dumps({**statistics, "norm_obs": 0}),
        json.dumps({**statistics, "norm_reward": None}),
        json.dumps({**statistics, "obs_var": [*statistics["obs_var"][:-1], "1.0"]}),
        json.dumps({**statistics, "obs_mean": [str(v) for v in statistics["obs_mean"]]}),
        json.dumps({**statistics, "obs_mean": [True, *statistics["obs_mean"][1:]]}),
        json.dumps({**statistics, "obs_var": [-1.0, *statistics["obs_var"][1:]]}),
        json.dumps({**statistics, "epsilon": 0.0}),
        json.dumps({**statistics, "clip_obs": "10"}),
        text.replace('"obs_var": [', '"obs_var": [Infinity, ', 1).replace(f", {statistics['obs_var'][-1]}]", "]", 1),
        text.replace('"gamma": 0.98', '"gamma": NaN'),
        text[:-1] + ', "norm_obs": false}',  # a duplicate key: json would keep the last
        text[:-1] + ', "extra": ' + "[" * 5000 + "]" * 5000 + "}",
        "[" * 100000 + "]" * 100000,
        text.replace("{", "{\"obs_mean\": [0], ", 1),
    ]
    return variants


def test_mutated_statistics_are_refused(tmp_path: Path, marker_module: Path, reference) -> None:
    rng = np.random.default_rng(5)
    card = json.loads((SHIPPED_MODEL / CARD).read_text())
    statistics = json.loads((SHIPPED_MODEL / NORMALIZATION).read_text())
    model = copy_model(tmp_path, "m")
    keys = sorted(statistics)
    edits = [json.dumps({**statistics, key: REPLACEMENTS[rng.integers(len(REPLACEMENTS))]})
             for key in (keys[rng.integers(len(keys))] for _ in range(30))]  # fmt: skip
    fixed = _statistics_variants(statistics)
    for text in [*fixed, *edits]:
        (model / NORMALIZATION).write_text(text)
        edited = copy.deepcopy(card)
        edited["files"][NORMALIZATION] = sha256(model / NORMALIZATION)
        (model / CARD).write_text(json.dumps(edited))
        seal(model)
        outcome = attempt(model, reference, marker_module)
        assert outcome == "refused" or (text not in fixed and outcome == "identical"), text[:200]


def test_links_missing_unlisted_duplicate_and_deep_cards_are_refused(tmp_path: Path, marker_module: Path, reference) -> None:
    card = json.loads((SHIPPED_MODEL / CARD).read_text())
    outside = copy_model(tmp_path, "outside")
    cases = {}
    for name in ("policy.pt", NORMALIZATION, CARD, CARD_DIGEST):  # a link out of the directory, the target intact
        model = copy_model(tmp_path, f"link-{name}")
        (model / name).unlink()
        os.symlink(outside / name, model / name)
        cases[f"symlink {name}"] = model
    model = copy_model(tmp_path, "linked-dir")
    shutil.rmtree(model)
    os.symlink(outside, model)
    cases["symlinked directory"] = model
    model = copy_model(tmp_path, "unlisted")  # normalization.json present but left out of the card: not skipped silently
    edited = copy.deepcopy(card)
    del edited["files"][NORMALIZATION]
    (model / CARD).write_text(json.dumps(edited))
    seal(model)
    cases["unlisted statistics"] = model
    model = copy_model(tmp_path, "absent")  # ... nor absent altogether while the card says it normalizes
    (model / NORMALIZATION).unlink()
    (model / CARD).write_text(json.dumps(edited))
    seal(model)
    cases["statistics absent"] = model
    model = copy_model(tmp_path, "missing")
    (model / "optimizer.pt").unlink()
    cases["listed file missing"] = model
    model = copy_model(tmp_path, "extra")
    (model / "notes.txt").write_text("x")
    cases["unlisted file"] = model
    model = copy_model(tmp_path, "subfolder")
    (model / "sub").mkdir()
    cases["sub-folder"] = model
    model = copy_model(tmp_path, "duplicate")
    text = (SHIPPED_MODEL / CARD).read_text()
    (model / CARD).write_text(text.rstrip()[:-1] + ',\n  "algorithm": "PPO"\n}\n')
    seal(model)
    cases["duplicate key"] = model
    for depth in (40, 100000):
        model = copy_model(tmp_path, f"deep{depth}")
        (model / CARD).write_text(text.rstrip()[:-1] + ',\n  "deep": ' + "[" * depth + "]" * depth + "\n}\n")
        seal(model)
        cases[f"nested {depth} deep"] = model
    model = copy_model(tmp_path, "no-digest")
    (model / CARD_DIGEST).unlink()
    cases["no digest"] = model
    model = copy_model(tmp_path, "identity")  # the audit's silent activation swap
    edited = copy.deepcopy(card)
    edited["policy"]["arguments"]["activation_fn"]["class"] = "torch.nn.modules.linear.Identity"
    (model / CARD).write_text(json.dumps(edited, indent=2) + "\n")
    cases["Identity activation, unsealed"] = model
    model = copy_model(tmp_path, "policy-string")
    (model / CARD).write_text(json.dumps({**card, "policy": "x"}))
    seal(model)
    cases['"policy": "x"'] = model
    model = copy_model(tmp_path, "nan-weights")  # would act NaN at the first step
    import torch

    weights = torch.load(model / "policy.pt", weights_only=True)
    next(tensor for tensor in weights.values() if tensor.is_floating_point())[0] = float("nan")
    torch.save(weights, model / "policy.pt")
    edited = copy.deepcopy(card)
    edited["files"]["policy.pt"] = sha256(model / "policy.pt")
    (model / CARD).write_text(json.dumps(edited))
    seal(model)
    cases["NaN weights"] = model
    for case, model in cases.items():
        assert attempt(model, reference, marker_module) == "refused", case


def test_a_residual_whose_base_is_itself_is_refused_in_one_line(tmp_path: Path) -> None:
    from wmr_train.agent import RESIDUAL_STSMC_MODEL
    from wmr_train.card import fingerprint

    model = tmp_path / "residual"
    shutil.copytree(RESIDUAL_STSMC_MODEL, model)
    card = json.loads((model / CARD).read_text())
    card["action_map"]["base"] = "residual-stsmc"
    card["fingerprint"] = fingerprint(card["env_kwargs"], card["action_map"])
    (model / CARD).write_text(json.dumps(card))
    seal(model)
    with pytest.raises(ValueError, match="residual base must be a classical agent, not the learned agent 'residual-stsmc'"):
        LearnedAgent(model, expected_action_map={"kind": "residual"})


def test_the_hostile_card_counts(capsys) -> None:
    """Runs last in this module: the counts over every attempt above (printed for the record)."""
    if OUTCOMES["tried"] < 100:
        pytest.skip("run with the whole module to count")
    with capsys.disabled():
        print(f"\nhostile cards: {OUTCOMES}")
    assert OUTCOMES["code executed"] == 0 and OUTCOMES["tried"] == OUTCOMES["refused"] + OUTCOMES["identical"]
