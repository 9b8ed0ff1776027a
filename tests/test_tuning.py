"""The tuner (wmr_bench.tuning) and the tuned-gains files (wmr_baselines.tuned), without Ray (the serial engine).

Ray's own tests, on a two-node cluster, are in tests/test_ray_cluster.py.
"""

import functools
import json
import math
from pathlib import Path

import pytest

import wmr_baselines
from wmr_baselines import CLASSICAL, OPT_IN, make_agent
from wmr_baselines.tuned import TUNED_DIR, read_tuned, shipped_names, tuned_agents, tuned_name
from wmr_bench.engine import SerialEngine
from wmr_bench.tuning import (
    GRIDS,
    TUNING_SEED,
    Objective,
    TuneSettings,
    evaluate_gains,
    open_study,
    run_study,
    sampler_seed,
    search_space,
    tune,
)


def bowl(gains, calls=None):
    """A toy objective with its minimum 0 at x = 3, y = 0.5 (y searched on a log scale)."""
    if calls is not None:
        calls.append(dict(gains))
    return {"value": (gains["x"] - 3.0) ** 2 + math.log(gains["y"] / 0.5) ** 2, "env_steps": 1}


def toy_study(tmp_path, resume=False, seed=0):
    import optuna

    def sampler(trials: int):
        return optuna.samplers.TPESampler(seed=sampler_seed(seed, trials), multivariate=True)

    return open_study(tmp_path / "toy.journal", "bowl", "minimize", sampler, {"objective": "bowl"}, resume)


def toy_space():
    from optuna.distributions import FloatDistribution

    return {"x": FloatDistribution(-10.0, 10.0), "y": FloatDistribution(0.01, 100.0, log=True)}


def test_the_tuner_finds_the_known_optimum_of_a_toy_objective_within_its_budget(tmp_path):
    calls = []
    study = toy_study(tmp_path)
    run = run_study(study, toy_space(), functools.partial(bowl, calls=calls), trials=80, engine=SerialEngine())
    assert run.evaluated == len(calls) == 80
    best = study.best_trial.params
    assert abs(best["x"] - 3.0) < 0.3 and abs(math.log(best["y"] / 0.5)) < 0.3, best
    assert study.best_value < 0.1


def test_a_resumed_study_keeps_its_finished_trials_and_reruns_an_interrupted_one(tmp_path):
    calls = []
    study = toy_study(tmp_path)
    run_study(study, toy_space(), functools.partial(bowl, calls=calls), trials=5, engine=SerialEngine())
    interrupted = study.ask(toy_space())  # a trial left running, as by a killed run
    finished = {t.number: t.value for t in study.trials if t.value is not None}
    with pytest.raises(ValueError, match="--resume"):
        toy_study(tmp_path)
    resumed = toy_study(tmp_path, resume=True)
    run = run_study(resumed, toy_space(), functools.partial(bowl, calls=calls), trials=8, engine=SerialEngine())
    assert run.resumed == [interrupted.number] and run.evaluated == 3 and len(calls) == 8
    assert calls[5] == interrupted.params  # the interrupted trial's gains are evaluated first
    assert {t.number: t.value for t in resumed.trials if t.number in finished} == finished
    assert resumed.user_attrs["interrupted"] == [interrupted.number]


def test_a_resumed_study_asks_new_points_not_its_first_trials_again(tmp_path):
    """Killed after 3 trials of TPE's random start and resumed, a study draws 3 points it has not drawn: a sampler seeded
    as at the start would draw the first 3 again (as a resumed CrossQ study did, its trials 12 to 14 those of 1 to 3);
    and two studies resumed alike draw alike."""
    points = []
    for folder in (tmp_path / "a", tmp_path / "b"):
        run_study(toy_study(folder), toy_space(), bowl, trials=3, engine=SerialEngine())
        resumed = toy_study(folder, resume=True)
        run_study(resumed, toy_space(), bowl, trials=6, engine=SerialEngine())
        points.append([(t.params["x"], t.params["y"]) for t in resumed.trials])
    assert len(set(points[0])) == 6 and points[0] == points[1]


def test_resuming_with_other_settings_is_refused_naming_the_setting(tmp_path):
    import optuna

    open_study(tmp_path / "s.journal", "iae", "minimize", lambda _: optuna.samplers.TPESampler(), {"episodes": 4}, resume=False)
    with pytest.raises(ValueError, match="episodes was 4, now 8"):
        open_study(tmp_path / "s.journal", "iae", "minimize", lambda _: optuna.samplers.TPESampler(), {"episodes": 8}, resume=True)


def test_an_env_steps_budget_stops_the_study(tmp_path):
    run = run_study(toy_study(tmp_path), toy_space(), bowl, trials=100, engine=SerialEngine(), env_steps=7, steps_per_trial=1)
    assert run.evaluated == 7


def test_the_search_space_spans_a_decade_each_side_of_every_positive_default():
    """... but where the agent's TUNING_RANGES narrows a gain to where its law is defined (the MPC's horizon)."""
    for name in CLASSICAL:
        space = search_space(name)
        ranges = getattr(wmr_baselines.AGENTS[name], "TUNING_RANGES", {})
        for gain, distribution in space.items():
            default = wmr_baselines.gain_defaults(name)[gain]
            low, high = ranges.get(gain, (default / 10, default * 10))
            assert distribution.log and math.isclose(distribution.low, low) and math.isclose(distribution.high, high)
            assert low <= default <= high
    assert "a_s" not in search_space("fsmc-sign") and "a_s" in search_space("fsmc")
    assert "k_1" not in search_space("stsmc")  # derived from the disturbance rate bound by default


def test_a_trial_scores_the_iae_of_its_robots_from_the_tuning_seed():
    result = evaluate_gains({"m_x": 1.0}, agent="fbtc", episodes=2, objective=Objective("iae", lam=0.5))
    from wmr_bench.tuning import rollout

    run = rollout(make_agent("fbtc"), num_envs=2, seed=TUNING_SEED)
    assert math.isclose(result["iae"], run.iae().mean()) and math.isclose(result["p_avg"], run.p_avg().mean())
    assert math.isclose(result["value"], result["iae"] + 0.5 * result["p_avg"])
    assert result["env_steps"] == 2000


def test_a_trial_runs_the_agent_at_its_env_period():
    from wmr_bench.tuning import rollout

    result = evaluate_gains({}, agent="fsmc", episodes=1, objective=Objective(), env_kwargs={"dt": 0.02})
    run = rollout(make_agent("fsmc", dt=0.02), num_envs=1, seed=TUNING_SEED, dt=0.02)
    assert "error" not in result and result["iae"] == run.iae().mean() and result["env_steps"] == 1000


@pytest.mark.parametrize(("settings", "named"), [
    ({"trials": 0}, "trials"), ({"episodes": 1.5}, "episodes"), ({"env_steps": True}, "env_steps"), ({"sampler": "random"}, "sampler"),
    ({"objective": "effort"}, "objective"), ({"lambdas": (math.inf,)}, "lambda"), ({"lambdas": (-0.1,)}, "lambda"),
])  # fmt: skip
def test_tune_settings_refuse_a_bad_value_naming_it(settings, named):
    with pytest.raises(ValueError, match=named):
        TuneSettings(agent="fbtc", **settings)


def test_gains_the_env_refuses_score_worst():
    assert evaluate_gains({"beta_1": -1.0}, agent="fsmc", episodes=1, objective=Objective())["value"] == math.inf


def tiny_tune(tmp_path, **kwargs):
    settings = TuneSettings(agent="fbtc", trials=3, episodes=2, out=tmp_path, command="wmr tune fbtc (test)", **kwargs)
    return tune(settings, SerialEngine())


def test_tune_writes_gains_with_their_card_that_make_agent_loads(tmp_path, monkeypatch):
    documents = tiny_tune(tmp_path, lambdas=(0.0, 0.01))
    assert [d["name"] for d in documents] == ["fbtc-tuned", "fbtc-tuned-lam0.01"]
    document = documents[0]
    card = document["card"]
    assert card["budget"]["trials_completed"] == 3 and card["budget"]["env_steps_used"] == 3 * 2 * 1000
    assert card["seeds"]["first"] == TUNING_SEED and card["command"] == "wmr tune fbtc (test)"
    assert card["versions"]["optuna"] and card["env"]["fingerprint"]
    assert document["result"]["defaults_value"] >= document["result"]["value"]  # the defaults were trial 0
    monkeypatch.setattr("wmr_baselines.tuned.TUNED_DIR", tmp_path / "fbtc")
    monkeypatch.setattr("wmr_baselines.tuned.tuned_agents", functools.partial(tuned_agents, tmp_path / "fbtc"))
    agent = make_agent("fbtc-tuned")
    assert agent.eps_xc == document["gains"]["eps_xc"]
    assert make_agent("fbtc-tuned-lam0.01").m_x == documents[1]["gains"]["m_x"]
    with pytest.raises(ValueError, match="fixed by its tuned-gains file"):
        make_agent("fbtc-tuned", m_x=2.0)


def test_the_grid_sampler_evaluates_every_grid_point_once(tmp_path, monkeypatch):
    monkeypatch.setitem(GRIDS, "kanayama", {"K_x": (50.0, 100.0), "K_y": (900.0,)})
    settings = TuneSettings(agent="kanayama", sampler="grid", objective="return", episodes=1, out=tmp_path)
    (document,) = tune(settings, SerialEngine())
    assert sorted(t.params["K_x"] for t in document["trials"]) == [50.0, 100.0] and settings.trials == 2
    assert document["name"] == "kanayama (return)" and "path" not in document  # the return objective writes no gains file


@pytest.fixture(scope="module")
def tuned_file(tmp_path_factory):
    """A valid tuned-gains file of a tiny tuning run, made once for the tests that edit copies of it."""
    out = tmp_path_factory.mktemp("tuned")
    tiny_tune(out)
    return out / "fbtc" / "fbtc-tuned.json"


def rewrite(path, change):
    document = json.loads(path.read_text())
    change(document)
    path.write_text(json.dumps(document))
    return path


@pytest.mark.parametrize(
    ("change", "field"),
    [
        (lambda d: d["card"]["env"].update(fingerprint="0" * 64), "card.env.fingerprint"),
        (lambda d: d["card"]["env"].update(env_kwargs={"dt": 0.02}), "card.env.fingerprint"),
        (lambda d: d["gains"].update(kapa=1.0), "gains.kapa"),
        (lambda d: d["gains"].update(m_x=float("nan")), "gains.m_x"),
        (lambda d: d.update(agent="ppo"), "'agent'"),
        (lambda d: d.update(name="fsmc-tuned"), "'name'"),
        (lambda d: d.pop("objective"), "objective.lambda"),
        (lambda d: d["objective"].update({"lambda": math.inf}), "objective.lambda"),
        (lambda d: d.update(format="pickle"), "'format'"),
    ],
)
def test_a_tuned_gains_file_with_a_bad_field_is_refused_naming_the_field(tuned_file, tmp_path, change, field):
    path = tmp_path / tuned_file.name
    path.write_bytes(tuned_file.read_bytes())
    read_tuned(path)
    with pytest.raises(ValueError, match=field.replace(".", r"\.")):
        read_tuned(rewrite(path, change))


def test_every_classical_agent_ships_gains_tuned_with_one_budget():
    shipped = tuned_agents()
    laws = list(CLASSICAL)  # the control laws and the realistic MPC
    assert {tuned_name(name) for name in laws} <= set(shipped), sorted(shipped)
    budgets = {json.dumps(shipped[tuned_name(name)].document["card"]["budget"]["trials"]) for name in laws}
    episodes = {shipped[tuned_name(name)].document["card"]["seeds"]["count"] for name in laws}
    assert len(budgets) == 1 and len(episodes) == 1
    assert set(shipped_names()) == set(shipped) and TUNED_DIR.name == "tuned"


def test_the_shipped_mpc_tuned_is_the_best_trial_of_its_committed_study():
    optuna = pytest.importorskip("optuna")
    study_folder = Path(__file__).resolve().parent.parent / "data" / "tuning" / "mpc-study"  # data, beside the code
    written = study_folder / "mpc" / "mpc-tuned.json"
    assert (TUNED_DIR / "mpc-tuned.json").read_bytes() == written.read_bytes()  # shipped as the command wrote it
    tuned = tuned_agents()["mpc-tuned"]
    storage = optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(str(study_folder / "mpc" / "study.journal")))
    study = optuna.load_study(study_name=tuned.document["card"]["study"]["name"], storage=storage)
    completed = [trial for trial in study.trials if trial.state == optuna.trial.TrialState.COMPLETE]
    assert len(completed) == tuned.document["card"]["budget"]["trials_completed"] == 120
    assert study.best_trial.number == tuned.document["result"]["best_trial"]
    assert study.best_trial.params == tuned.gains and study.best_value == tuned.document["result"]["value"]
    assert completed[0].params == tuned.document["result"]["defaults"]  # the first trial is the agent's defaults
    agent = make_agent("mpc-tuned")
    assert (agent.lam, agent.horizon, agent.terminal_weight, agent.smoothing) == tuple(tuned.gains[k] for k in
                                                                                       ("lam", "horizon", "terminal_weight", "smoothing"))


def test_opt_in_agents_and_their_tuned_gains_stay_out_of_the_default_run():
    from wmr_bench.choices import tuned_companions

    default = [name for name in wmr_baselines.AGENTS if name not in OPT_IN]
    companions = tuned_companions(default)
    assert "mpc-tuned" in shipped_names() and "mpc-tuned" not in companions
    assert {tuned_name(name) for name in default if name in CLASSICAL} == set(companions)


LAW = '''
import numpy as np


class Proportional:
    """Drive along r' - kp e, turn toward it with gain k_heading."""

    def __init__(self, kp=2.0, k_heading=5.0, label="p", dt=0.01):
        self.kp, self.k_heading, self.dt = kp, k_heading, dt

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        o = np.atleast_2d(observation)
        wx, wy = o[:, 6] - self.kp * o[:, 0], o[:, 7] - self.kp * o[:, 1]
        c, s = o[:, 4], o[:, 5]
        return np.stack((c * wx + s * wy, self.k_heading * np.arctan2(c * wy - s * wx, c * wx + s * wy)), axis=1), state
'''


def test_wmr_tune_tunes_the_keyword_gains_of_your_own_law_from_a_file(tmp_path, capsys):
    from wmr_cli.wmr import main

    law = tmp_path / "lab" / "law.py"
    law.parent.mkdir()
    law.write_text(LAW)
    out = tmp_path / "tune"
    assert main(["tune", f"mine={law}:Proportional", "--trials", "4", "--episodes", "2", "--serial", "--out", str(out)]) == 0
    document = json.loads((out / "mine" / "mine-tuned.json").read_text())
    assert set(document["gains"]) == {"kp", "k_heading"}  # numeric keyword gains; dt and a string are not searched
    assert document["law"] == f"{law}:Proportional" and document["card"]["budget"]["trials_completed"] == 4
    assert document["result"]["defaults"] == {"kp": 2.0, "k_heading": 5.0}  # trial 0: the law's defaults
    assert document["result"]["value"] <= document["result"]["defaults_value"]
    assert "mine-tuned" in capsys.readouterr().out
    assert main(["tune", "mine=nosuch_module_abc:Law", "--serial", "--out", str(out)]) == 2
    assert "no module 'nosuch_module_abc'" in capsys.readouterr().err
    assert main(["tune", "fsmcc", "--serial", "--out", str(out)]) == 2
    assert "did you mean 'fsmc'?" in capsys.readouterr().err


def test_one_broken_tuned_file_refuses_only_its_own_agent(tmp_path, monkeypatch):
    for path in TUNED_DIR.glob("*.json"):
        (tmp_path / path.name).write_bytes(path.read_bytes())
    (tmp_path / "fsmc-tuned.json").write_text('{"format": "wmr-tuned-gains", "format": "x"}')
    monkeypatch.setattr("wmr_baselines.tuned.TUNED_DIR", tmp_path)
    with pytest.raises(ValueError, match="fsmc-tuned.json: key 'format' appears twice"):
        make_agent("fsmc-tuned")
    assert make_agent("fbtc-tuned").eps_xc == json.loads((TUNED_DIR / "fbtc-tuned.json").read_text())["gains"]["eps_xc"]


def test_the_return_objective_refuses_lambdas():
    with pytest.raises(ValueError, match="the return objective has no lambda"):
        TuneSettings(agent="fbtc", objective="return", lambdas=(0.1,))


def test_wmr_tune_on_the_realistic_env_tunes_a_predicted_law_on_its_training_seeds_and_names_the_env(tmp_path):
    import gymnasium

    from wmr_bench.tuning import rollout
    from wmr_cli.wmr import main
    from wmr_gym import REALISTIC_ENV_ID, REALISTIC_STRESSORS
    from wmr_gym.fingerprint import fingerprint

    out = tmp_path / "tune"
    argv = ["tune", "stsmc-predicted", "--env", REALISTIC_ENV_ID, "--trials", "2", "--episodes", "2", "--serial", "--out", str(out)]
    assert main(argv) == 0
    path = out / "stsmc-predicted-realistic" / "stsmc-predicted-realistic-tuned.json"
    document = json.loads(path.read_text())
    assert document["name"] == "stsmc-predicted-realistic-tuned" and document["agent"] == "stsmc-predicted"
    assert document["card"]["env"] == {"env_id": REALISTIC_ENV_ID, "env_kwargs": REALISTIC_STRESSORS,
                                       "fingerprint": fingerprint(REALISTIC_STRESSORS)}  # fmt: skip
    assert fingerprint(REALISTIC_STRESSORS) != fingerprint({}) and document["card"]["seeds"]["first"] == TUNING_SEED
    assert set(document["gains"]) == set(search_space("stsmc"))  # the law's gains; the predictor's loop is the env's
    # trial 0 is the defaults: the predictor built for the realistic loop (one period, 20 ms lag) on the realistic env's robots
    env = gymnasium.make_vec(REALISTIC_ENV_ID, num_envs=1, vectorization_mode="vector_entry_point")
    realistic = rollout(make_agent("stsmc-predicted", env=env), num_envs=2, seed=TUNING_SEED, env_id=REALISTIC_ENV_ID)
    assert document["result"]["defaults_tuning_iae"] == pytest.approx(realistic.iae().mean(), rel=1e-12)
    ideal = rollout(make_agent("stsmc-predicted"), num_envs=2, seed=TUNING_SEED)
    assert document["result"]["defaults_tuning_iae"] != pytest.approx(ideal.iae().mean(), rel=1e-3)
    assert read_tuned(path).name == "stsmc-predicted-realistic-tuned"


def test_the_shipped_realistic_tuned_gains_load_through_make_agent_with_the_predictor_for_the_env():
    import gymnasium

    from wmr_gym import REALISTIC_ENV_ID

    shipped = tuned_agents()
    stsmc = shipped["stsmc-realistic-tuned"]
    assert stsmc.document["card"]["env"]["env_id"] == REALISTIC_ENV_ID and stsmc.document["card"]["seeds"]["first"] == TUNING_SEED
    assert make_agent("stsmc-realistic-tuned").beta == stsmc.gains["beta"]
    predicted = shipped["stsmc-predicted-realistic-tuned"]
    agent = make_agent("stsmc-predicted-realistic-tuned", env=gymnasium.make(REALISTIC_ENV_ID))
    assert agent.law.beta == predicted.gains["beta"] and (agent.loop.latency, agent.loop.actuator_lag) == (1, 0.02)
    budgets = {(t.document["card"]["budget"]["trials_completed"], t.document["card"]["seeds"]["count"]) for t in shipped.values()
               if t.document["card"]["env"]["env_id"] == REALISTIC_ENV_ID}  # fmt: skip
    assert budgets == {(120, 48)}  # the ideal-loop tuning's budget


@pytest.mark.parametrize(
    ("source", "change", "field"),
    [
        ("stsmc-realistic-tuned", lambda d: d["card"]["env"].update(env_id="WMRSlip-v0"), "'name'"),
        ("stsmc-realistic-tuned", lambda d: d["card"]["env"].update(env_id="WMRSlip-v1"), "card.env.env_id"),
        ("stsmc-realistic-tuned", lambda d: d["card"]["env"]["env_kwargs"].update(latency=2), "card.env.fingerprint"),
        ("stsmc-tuned", lambda d: (d.update(name="stsmc-realistic-tuned"), d["card"]["env"].update(env_id="WMRSlipRealistic-v0")),
         "card.env.fingerprint"),  # ideal-loop gains relabelled as realistic ones
        ("stsmc-predicted-realistic-tuned", lambda d: d["gains"].update(latency=1), "gains.latency"),  # a loop setting is no gain
    ],
)  # fmt: skip
def test_a_realistic_tuned_file_is_refused_by_make_agent_in_one_line_naming_the_field(tmp_path, monkeypatch, source, change, field):
    document = json.loads((TUNED_DIR / f"{source}.json").read_text())
    change(document)
    (tmp_path / f"{document['name']}.json").write_text(json.dumps(document))
    monkeypatch.setattr("wmr_baselines.tuned.TUNED_DIR", tmp_path)
    with pytest.raises(ValueError, match=field.replace(".", r"\.")) as refused:
        make_agent(document["name"])
    assert "\n" not in str(refused.value)
