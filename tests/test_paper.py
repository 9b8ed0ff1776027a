"""`wmr paper`: Table I beside the paper's numbers, the claims check, the assumptions."""

from __future__ import annotations

import json

import pytest

from wmr_baselines import make_agent
from wmr_bench.paper import TABLE_I, claims
from wmr_bench.tuning import rollout
from wmr_cli.wmr import main


def metrics(iae, p_avg, chattering=(1.0, 2.0), kinematic=None):
    """Paper-scenario figures (FBTC, BSMC, FSMC); both BSMC laws get the BSMC figures unless ``kinematic``
    (IAE, P_avg) says otherwise for bsmc-kinematic."""
    found = {agent: {"iae": i, "p_avg": p} for agent, i, p in zip(("fbtc", "bsmc", "fsmc"), iae, p_avg, strict=True)}
    found["bsmc-kinematic"] = dict(found["bsmc"]) if kinematic is None else dict(zip(("iae", "p_avg"), kinematic, strict=True))
    found["fsmc"]["chattering"], sign = chattering
    found["fsmc-sign"] = {"chattering": sign}
    return found


def test_claims_follow_from_the_numbers():
    paper_like = [c.verdict for c in claims(metrics((3.2, 0.08, 0.04), (0.75, 1.1, 0.035)))]
    assert paper_like == ["holds"] * 5
    reversed_ = [c.verdict for c in claims(metrics((0.04, 0.08, 3.2), (0.035, 1.1, 0.75), chattering=(5.0, 2.0)))]
    assert reversed_ == ["does not hold"] * 5


def test_each_bsmc_claim_names_its_law_and_uses_that_law_only():
    found = claims(metrics((3.2, 0.08, 0.04), (0.75, 1.1, 0.035), kinematic=(26.0, 235.0)))
    ranking = {c.text.rsplit("BSMC = ", 1)[1]: c.verdict for c in found if c.text.startswith("IAE ranking")}
    assert ranking == {"bsmc": "holds", "bsmc-kinematic": "does not hold"}
    assert all("(bsmc-kinematic) 26" in c.evidence for c in found if c.text.endswith("BSMC = bsmc-kinematic") and "IAE" in c.text)


def test_paper_writes_table_i_beside_ours_with_ratios_and_claims(tmp_path, capsys):
    assert main(["paper", "--no-plots", "--out", str(tmp_path)]) == 0
    document = json.loads((tmp_path / "paper.json").read_text())
    for agent, (label, iae, p_avg) in TABLE_I.items():
        row = document["table_i"][agent]
        assert (row["paper_name"], row["iae_paper"], row["p_avg_paper"]) == (label, iae, p_avg)
        assert row["iae"] == pytest.approx(row["iae_x"] + row["iae_y"])
        assert row["p_avg"] == pytest.approx(row["v_rate_squared"] + row["omega_squared"])
    # the verdicts against the claims' conditions evaluated here on episodes run apart from `wmr paper`
    runs = {agent: rollout(make_agent(agent), scenario="paper").metrics()[0] for agent in ("fbtc", "bsmc", "bsmc-kinematic", "fsmc",
                                                                                          "fsmc-sign")}  # fmt: skip
    for agent in TABLE_I:
        for metric in ("iae", "p_avg"):
            assert document["table_i"][agent][metric] == pytest.approx(runs[agent][metric], rel=1e-9), (agent, metric)
    expected = []
    for law in ("bsmc", "bsmc-kinematic"):
        iae, p_avg = ({agent: runs[agent][metric] for agent in ("fsmc", law, "fbtc")} for metric in ("iae", "p_avg"))
        expected += [iae["fsmc"] < iae[law] < iae["fbtc"], p_avg["fsmc"] < min(p_avg[law], p_avg["fbtc"])]
    expected.append(runs["fsmc"]["chattering"] < runs["fsmc-sign"]["chattering"])
    assert [c["verdict"] for c in document["claims"]] == ["holds" if holds else "does not hold" for holds in expected]
    assert len(document["assumptions"]) >= 7
    printed = capsys.readouterr().out
    assert "3.2127" in printed and "FMSMC" in printed and ("HOLDS" in printed or "DOES NOT HOLD" in printed)
    text = (tmp_path / "paper.md").read_text()
    assert "## Assumptions" in text and "v = 0 guard" in text and "kappa_1" in text
    assert "BSMC is unknown" in text and "BSMC is unknown" in printed
    assert set(document["bsmc_laws"]) == {"bsmc", "bsmc-kinematic"}


def test_the_claims_check_says_which_verdicts_change_with_tuned_gains():
    from wmr_bench.paper import claim_changes, tuned_metrics

    paper_gains = metrics((3.2, 0.08, 0.04), (0.75, 1.1, 0.035))
    assert tuned_metrics(paper_gains) is None  # no tuned variants run
    tuned = {**paper_gains, **{f"{agent}-tuned": row for agent, row in metrics((3.2, 0.08, 0.04), (0.75, 1.1, 5.0)).items()}}
    changes = claim_changes(claims(paper_gains), claims(tuned_metrics(tuned)))
    assert [c["changes_with_tuning"] for c in changes] == [False, True, False, True, False]  # the two effort claims change
    assert [c["verdict_tuned_gains"] for c in changes if c["changes_with_tuning"]] == ["does not hold"] * 2
