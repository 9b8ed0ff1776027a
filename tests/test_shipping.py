"""python -m wmr_bench.shipping: a learner's best training seed on the selection episodes, shipped with its choice on
its card; every refusal names what is wrong, and nothing but a model directory is replaced."""

from __future__ import annotations

import filecmp
import json
import shutil
from pathlib import Path

import pytest

from wmr_bench import shipping
from wmr_cli.wmr import main as wmr
from wmr_train.model_store import read_model

LEADERBOARD_SAC = Path(__file__).resolve().parents[1] / "data" / "leaderboard" / "sac"


def select(tmp_path: Path, seed: int = shipping.SELECTION_SEED, families: dict[str, tuple[int, ...]] | None = None) -> Path:
    """A selection run of committed SAC seeds on 3 random episodes from ``seed``, by default one family ``sac-seeds`` of
    seeds 0 and 3 (``families``: name -> seeds, each under ``tmp_path/name``); its results.json."""
    families = {"sac-seeds": (0, 3)} if families is None else families
    models = []
    for name, chosen in families.items():
        folder = tmp_path / name
        for s in chosen:
            shutil.copytree(LEADERBOARD_SAC / f"seed_{s}", folder / f"seed_{s}")
        models += ["--model", f"{name}={folder}"]
    out = tmp_path / "selection"
    argv = ["bench", "--agents", "fsmc", *models, "--scenarios", "random", "--episodes", "3",
            "--seed", str(seed), "--json-only", "--no-progress", "--num-cpus", "1", "--out", str(out)]  # fmt: skip
    assert wmr(argv) == 0
    return out / "results.json"


def test_the_seed_of_lowest_mean_iae_on_the_selection_episodes_is_shipped_with_its_record(tmp_path: Path, capsys) -> None:
    results = select(tmp_path)
    runs = json.loads(results.read_text())["per_seed"]["random"]["sac-seeds"]
    best = min(runs, key=lambda run: run["iae_mean"])["training_seed"]
    out = tmp_path / "shipped" / "sac"
    assert shipping.main([str(results), "sac-seeds", str(out)]) == 0
    assert f"training seed {best} of [0, 3]" in capsys.readouterr().out
    card = read_model(out).card  # its hashes and digest check
    record = card["selection"]
    assert record["selected_seed"] == best == card["seed"] and record["training_seeds"] == [0, 3]
    assert record["evaluation_seeds"].startswith("1000100..1000102") and "--model sac-seeds=" in record["command"]
    assert {s: v["iae_mean"] for s, v in record["scores"].items()} == {str(r["training_seed"]): r["iae_mean"] for r in runs}
    source = tmp_path / "sac-seeds" / f"seed_{best}"
    assert all(filecmp.cmp(source / name, out / name, shallow=False) for name in card["files"])
    assert {k: v for k, v in card.items() if k not in ("selection", "from_scratch")} == read_model(source).card
    assert card["from_scratch"].startswith("trained from random weights by SAC") and "action map: velocity" in card["from_scratch"]
    # shipped again over its own model directory: replaced, the same choice
    assert shipping.main([str(results), "sac-seeds", str(out)]) == 0
    assert read_model(out).card["selection"] == record


def test_a_tie_goes_to_the_lower_seed() -> None:
    runs = [{"training_seed": s, "iae_mean": 0.05, "p_avg_mean": p} for s, p in ((4, 10.0), (2, 90.0), (7, 1.0))]
    document = {"settings": {"seeds": [shipping.SELECTION_SEED], "models": {"a": ["x"]}}, "per_seed": {"random": {"a": runs}}}
    assert shipping.selection(document, "a")["selected_seed"] == 2


def test_of_several_families_the_lowest_chosen_seed_ships_and_each_familys_choice_is_recorded() -> None:
    def runs(scores: dict[int, float]) -> list[dict]:
        return [{"training_seed": s, "iae_mean": v, "p_avg_mean": 40.0 + s} for s, v in scores.items()]

    families = {"short": runs({0: 0.040, 1: 0.031, 2: 0.036}), "long": runs({0: 0.030, 1: 0.034}), "tied": runs({5: 0.030, 6: 0.05})}
    document = {"settings": {"seeds": [shipping.SELECTION_SEED], "models": {name: [name] for name in families}},
                "per_seed": {"random": families}}  # fmt: skip
    record = shipping.family_selection(document, ["short", "long"])
    assert record["agent"] == "long" and record["selected_seed"] == 0 and record["siblings"] == ["long"]
    assert record["families"] == {"short": {"selected_seed": 1, "iae_mean": 0.031, "p_avg_mean": 41.0},
                                  "long": {"selected_seed": 0, "iae_mean": 0.030, "p_avg_mean": 40.0}}  # fmt: skip
    assert record["rule"].startswith(shipping.RULE) and "several families" in record["rule"]
    assert shipping.family_selection(document, ["tied", "long"])["agent"] == "tied"  # a tie to the first named
    assert shipping.family_selection(document, ["short"]) == shipping.selection(document, "short")  # one: its own record
    with pytest.raises(ValueError, match="name each family of seeds once"):
        shipping.family_selection(document, ["long", "long"])


def test_the_command_ships_the_family_of_the_lowest_chosen_seed(tmp_path: Path, capsys) -> None:
    results = select(tmp_path, families={"sac-a": (0, 3), "sac-b": (1, 2)})
    per_seed = json.loads(results.read_text())["per_seed"]["random"]
    best = {name: min(runs, key=lambda run: (run["iae_mean"], run["training_seed"])) for name, runs in per_seed.items() if name != "fsmc"}
    family = min(best, key=lambda name: (best[name]["iae_mean"], name))
    out = tmp_path / "shipped"
    assert shipping.main([str(results), "sac-a", "sac-b", str(out)]) == 0
    assert f"{family}: training seed {best[family]['training_seed']} of" in capsys.readouterr().out
    record = read_model(out).card["selection"]
    assert record["agent"] == family and record["selected_seed"] == read_model(out).card["seed"] == best[family]["training_seed"]
    assert {name: entry["iae_mean"] for name, entry in record["families"].items()} == {name: run["iae_mean"] for name, run in best.items()}
    source = tmp_path / family / f"seed_{best[family]['training_seed']}"
    assert all(filecmp.cmp(source / name, out / name, shallow=False) for name in read_model(out).card["files"])


def test_refusals_name_the_episodes_the_agent_and_the_folder(tmp_path: Path, capsys) -> None:
    held_out = select(tmp_path / "held-out", seed=100_000)
    assert shipping.main([str(held_out), "sac-seeds", str(tmp_path / "out")]) == 2
    assert "must start at seed 1000100" in capsys.readouterr().err and not (tmp_path / "out").exists()
    results = select(tmp_path / "selection")
    assert shipping.main([str(results), "td3-seeds", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "'td3-seeds' has no training seeds" in err and "it has: sac-seeds" in err
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("mine")
    assert shipping.main([str(results), "sac-seeds", str(mine)]) == 2
    assert "is not a model directory" in capsys.readouterr().err and (mine / "notes.txt").read_text() == "mine"
    document = json.loads(results.read_text())
    document["per_seed"]["random"]["sac-seeds"] = document["per_seed"]["random"]["sac-seeds"][:1]
    with pytest.raises(ValueError, match="one training seed"):
        shipping.selection(document, "sac-seeds")


NOT_FROM_SCRATCH = [("init_from", {"init_from": {"model": "m"}}), ("distillation", {"distillation": {"expert": "mpc"}}),
                    ("action_map", {"action_map": {"kind": "residual", "base": "stsmc"}})]  # fmt: skip


@pytest.mark.parametrize(("field", "named"), NOT_FROM_SCRATCH)
def test_a_model_not_learned_from_scratch_is_refused_naming_its_card_field(field: str, named: dict) -> None:
    card = read_model(LEADERBOARD_SAC / "seed_0").card
    assert "no expert data, no classical base" in shipping.from_scratch(card)
    with pytest.raises(ValueError, match=f"card's {field}.*from scratch only"):
        shipping.from_scratch({**card, **named})
