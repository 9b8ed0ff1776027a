"""``wmr tune-learner`` (wmr_bench.learner_tuning): the search space, the trial's YAML, and a tiny study end to end."""

import functools
import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from wmr_bench.learner_tuning import ALGORITHMS, LearnerTuneSettings, params_of, search_space, trial_entry
from wmr_cli.wmr import main


def base_of(algo: str) -> dict:
    return LearnerTuneSettings(algo).base_entry


@pytest.mark.parametrize("algo", ALGORITHMS)
def test_the_shipped_yaml_is_the_first_trial_and_its_entry_comes_back_unchanged(algo: str) -> None:
    import inspect

    from wmr_train.cli import _algorithm
    from wmr_train.hyperparams import interpret

    base = base_of(algo)
    first = params_of(algo, base)
    assert first is not None, f"{algo}: its shipped YAML lies outside its search space"
    for name, distribution in search_space(algo).items():
        assert distribution._contains(distribution.to_internal_repr(first[name])), name
    again, shipped = interpret(trial_entry(algo, base, first)), interpret(base)
    for key, value in shipped.algorithm_kwargs.items():
        if key == "action_noise":
            assert type(again.algorithm_kwargs[key]) is type(value) and np.allclose(again.algorithm_kwargs[key]._sigma, value._sigma)
        elif key in ("learning_rate", "gamma"):
            assert again.algorithm_kwargs[key] == pytest.approx(value, rel=1e-12), key
        elif key == "policy_kwargs":  # a key written out holds the policy's own default (TQC's n_quantiles 25)
            written = again.algorithm_kwargs[key]
            defaults = {name: p.default for name, p in inspect.signature(_algorithm(algo).policy_aliases["MlpPolicy"]).parameters.items()}
            assert {**value, **{k: defaults[k] for k in written.keys() - value.keys()}} == written
        else:
            assert again.algorithm_kwargs[key] == value, key
    assert again.env_kwargs == shipped.env_kwargs and again.normalize_kwargs == pytest.approx(shipped.normalize_kwargs)


@pytest.mark.parametrize("algo", ALGORITHMS)
def test_every_sampled_trial_builds_its_algorithm(algo: str) -> None:
    """Random points of the space (and its corners' layouts) are entries the algorithm takes: no key it refuses."""
    import optuna
    import torch

    from wmr_train.cli import _algorithm, make_env
    from wmr_train.hyperparams import interpret

    torch.set_num_threads(1)
    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=7))
    base = base_of(algo)
    for _ in range(3):
        trial = study.ask(search_space(algo))
        params = interpret({**trial_entry(algo, base, trial.params), **({} if algo == "ppo" else {"buffer_size": 1000})})
        env = make_env("native", params.n_envs, 0, params)
        model = _algorithm(algo)(env=env, seed=0, device="cpu", **params.algorithm_kwargs)
        assert model.gamma == pytest.approx(1.0 - trial.params["one_minus_gamma"])
        assert model.batch_size == min(2 ** trial.params["batch_size_pow"], model.n_steps * params.n_envs if algo == "ppo" else math.inf)
        study.tell(trial, 0.0)


def small_conf(tmp_path: Path) -> Path:
    """train/sac.yml with a replay buffer and a warm-up a few hundred steps can fill."""
    entry = {**base_of("sac"), "learning_starts": 100, "buffer_size": 5000}
    path = tmp_path / "sac_small.yml"
    path.write_text(yaml.safe_dump({"WMRSlip-v0": entry}))
    return path


def test_a_tiny_study_keeps_its_best_trial_scored_as_the_benchmark_scores_it_and_resumes(tmp_path: Path, capsys) -> None:
    from wmr_bench.episodes import Condition, run_condition
    from wmr_train.agent import LearnedAgent
    from wmr_train.hyperparams import load

    conf, out = small_conf(tmp_path), tmp_path / "tune"
    argv = ["tune-learner", "sac", "--trials", "3", "--steps", "400", "--episodes", "2", "--serial", "--conf-file", str(conf),
            "--out", str(out)]
    assert main(argv) == 0
    card = json.loads((out / "sac" / "sac-tuned.json").read_text())
    values = [t["value"] for t in card["trials"]]
    assert len(values) == 3 and card["result"]["value"] == min(values)
    assert card["result"]["base_value"] == values[0]  # the shipped YAML's own trial came first
    assert card["budget"]["env_steps_used"] == 3 * 400 and card["seeds"]["tuning_first"] == 1000
    assert card["backend"] == "torch"
    best = next(t for t in card["trials"] if t["number"] == card["result"]["best_trial"])
    tuned = load(out / "sac" / "sac-tuned.yml")
    assert tuned.algorithm_kwargs["gamma"] == pytest.approx(1.0 - best["params"]["one_minus_gamma"])
    # the trial's score, recomputed by the benchmark's own episode runner on the tuning robots 1000, 1001
    model = next(t for t in (out / "sac" / "trials").iterdir() if json.loads((t / "run" / "sac" / "card.json").read_text())
                 ["command"].endswith(" ".join(["--out", str(t / "run")])) and yaml.safe_load((t / "conf.yml").read_text())
                 ["WMRSlip-v0"]["gamma"] == pytest.approx(1.0 - best["params"]["one_minus_gamma"]))  # fmt: skip
    ran = run_condition({"trial": LearnedAgent(model / "run" / "sac", name="trial")}, Condition("random"), [1000, 1001], keep_series=0)
    expected = np.mean([e.metrics["iae"] + 1e-5 * 10.0 * e.metrics["p_avg"] for e in ran])
    assert best["value"] == pytest.approx(expected, rel=1e-9)
    assert not (model / "run" / "last_model").exists()  # its replay buffer is not kept
    # a killed or finished study continues with --resume: the trials done are kept
    assert main([*argv[:3], "4", *argv[4:], "--resume"]) == 0
    again = json.loads((out / "sac" / "sac-tuned.json").read_text())
    assert [t["value"] for t in again["trials"]][:3] == values and len(again["trials"]) == 4
    # the learning page's table of the committed studies: its base trial and its best, as the card has them
    from wmr_bench.published import learner_tuning_table

    row = learner_tuning_table(out).splitlines()[-1].split(" | ")
    best = next(t for t in again["trials"] if t["number"] == again["result"]["best_trial"])
    assert row[0].strip("| ") == "sac" and row[1] == "torch" and row[2] == "4 x 400"
    assert row[4].startswith(f"{values[0]:.4g} (") and row[5].startswith(f"{again['result']['value']:.4g} (")
    assert row[6].startswith(f"{best['number']}, ") and f"one_minus_gamma {best['params']['one_minus_gamma']:.3g}" in row[7]
    capsys.readouterr()
    assert main(argv) == 2  # without --resume, the study exists
    assert "--resume" in capsys.readouterr().err


class Killed(BaseException):
    """What a kill does to a trial: it stops where it is, nothing after it runs (no ``except`` of the code catches it)."""


@pytest.mark.parametrize("backend", ["torch", "sbx"])
def test_a_trial_a_killed_run_left_running_continues_from_its_newest_checkpoint(backend: str, tmp_path: Path, monkeypatch,
                                                                                 capsys) -> None:  # fmt: skip
    """A trial killed after its checkpoints at 200 and 400 of 800 steps resumes, asked again, at 400: its model's card
    lists both segments and their training time, and the checkpoints' replay buffers are deleted once it is scored."""
    from wmr_bench.learner_tuning import TRIAL_CHECKPOINTS, evaluate_trial, trial_folder
    from wmr_train import callbacks

    if backend == "sbx":
        pytest.importorskip("sbx")

    base = yaml.safe_load(small_conf(tmp_path).read_text())["WMRSlip-v0"]
    params, steps = params_of("sac", base), 200 * TRIAL_CHECKPOINTS
    trial = functools.partial(evaluate_trial, params, algo="sac", base=base, steps=steps, seed=0, episodes=2, lam=1e-5,
                              directory=str(tmp_path / "study"), backend=backend)  # fmt: skip
    run = trial_folder(tmp_path / "study", params) / "run"
    store = callbacks.Checkpoints._on_step

    def killed_after_400_steps(self) -> bool:
        store(self)
        if self.num_timesteps >= 400:
            raise Killed
        return True

    with monkeypatch.context() as patch, pytest.raises(Killed):
        patch.setattr(callbacks.Checkpoints, "_on_step", killed_after_400_steps)
        trial()
    assert sorted(p.name for p in (run / "checkpoints").iterdir()) == ["sac_200_steps", "sac_400_steps"]
    assert not (run / "sac").exists()
    first_segment = json.loads((run / "checkpoints" / "sac_400_steps" / "card.json").read_text())["wall_time_s"]

    capsys.readouterr()
    result = trial()
    assert f"wmr train: {steps} steps (resumed at 400: {steps - 400}) in " in capsys.readouterr().out
    card = json.loads((run / "sac" / "card.json").read_text())
    assert card["num_timesteps"] == steps and [(s["from_step"], s["to_step"]) for s in card["segments"]] == [(0, 400), (400, steps)]
    assert card["segments"][0]["interrupted"] and "--resume" in card["segments"][1]["command"]
    assert card.get("backend", "torch") == backend
    assert result["train_s"] == card["wall_time_s"] >= first_segment and math.isfinite(result["value"])
    assert not (run / "checkpoints").exists() and not (run / "last_model").exists()
    assert trial() == result  # trained and scored, it is scored again without training


@pytest.mark.parametrize("argv, named", [
    (["tune-learner", "a2c"], "invalid choice"),
    (["tune-learner", "sac", "--trials", "0"], "trials"),
    (["tune-learner", "sac", "--steps", "-5"], "steps"),
    (["tune-learner", "td3", "--conf-file", "train/td3.yml", "--episodes", "0"], "episodes"),
    (["tune-learner", "ppo", "--backend", "sbx"], "--backend sbx trains --algo sac, td3, tqc, crossq, not ppo; use --backend torch"),
    (["tune-learner", "sac", "--backend", "jax"], "invalid choice"),
])  # fmt: skip
def test_bad_input_is_one_line_naming_it(argv, named, capsys, tmp_path) -> None:
    try:
        status = main([*argv, "--out", str(tmp_path / "out")])
    except SystemExit as exit_:  # argparse's own refusals
        status = exit_.code
    assert status == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and named in err
    assert not (tmp_path / "out").exists()


def test_a_base_yaml_without_the_objective_reward_is_refused_naming_it(tmp_path: Path, capsys) -> None:
    """The score is IAE + lambda t_f P_avg with the reward's own lambda: train/ppo.yml (the shaped reward) has none."""
    assert main(["tune-learner", "ppo", "--conf-file", "train/ppo.yml", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert "objective_lambda" in err and "train/ppo.yml" in err and len(err.splitlines()) == 1
    assert math.isfinite(LearnerTuneSettings("ppo").lam)


def test_a_tiny_sbx_study_trains_its_trials_with_sbx(tmp_path: Path, capsys) -> None:
    """--backend sbx: every trial is an SBX run (its model's card says so), and the study records the backend."""
    pytest.importorskip("sbx")
    out = tmp_path / "tune"
    argv = ["tune-learner", "sac", "--backend", "sbx", "--trials", "2", "--steps", "400", "--episodes", "2", "--serial",
            "--conf-file", str(small_conf(tmp_path)), "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    card = json.loads((out / "sac" / "sac-tuned.json").read_text())
    assert card["backend"] == "sbx" and len(card["trials"]) == 2 and all(math.isfinite(t["value"]) for t in card["trials"])
    models = [json.loads(c.read_text()) for c in (out / "sac" / "trials").glob("*/run/sac/card.json")]
    assert len(models) == 2 and all(m["backend"] == "sbx" for m in models)
    capsys.readouterr()
    assert main([*argv[:2], *argv[4:], "--resume"]) == 2  # a torch resume of an SBX study is refused
    assert "its backend was 'sbx', now 'torch'" in capsys.readouterr().err
