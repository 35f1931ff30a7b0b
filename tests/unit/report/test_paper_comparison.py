"""The paper's reference numbers, the side-by-side table, the claims and their LaTeX, on hand-made tables."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pandas as pd
import pytest

from qspirl.errors import ArtefactError
from qspirl.evaluation.stats import compare_agents
from qspirl.report.latex import latex_escape
from qspirl.report.paper_comparison import (
    CLAIM_COLUMNS,
    REPORTED_RUN,
    VERSUS_COLUMNS,
    agent_comparison_latex,
    claims_latex,
    paper_claims,
    versus_paper,
    versus_paper_latex,
)
from qspirl.report.paper_results import PAPER_COLUMNS, PAPER_HARDWARE, is_reference, load_paper_results

PAPER_TEX = [Path(__file__).resolve().parents[i] / "shared" / "paper" / "qspirl-paper.tex" for i in (3, 4)]
PAPER_NAMES = {"Q-Table": "qtable", "MLP": "mlp", "SNN": "snn", "QMLP": "qmlp", "QSNN": "qsnn"}


def ours_from_paper() -> pd.DataFrame:
    """The paper's table as if it were ours (reference mark removed), for claims to perturb."""
    table = load_paper_results().copy()
    table.attrs = {}
    return table


def set_values(table: pd.DataFrame, env: int, agent: str, **values: float) -> pd.DataFrame:
    """The table with some metrics of one env x agent replaced."""
    mask = (table["env"] == env) & (table["agent"] == agent)
    assert mask.sum() == 1
    for column, value in values.items():
        table.loc[mask, column] = value
    return table


def holds(claims: pd.DataFrame, claim: str, env: int | None = None) -> object:
    """The holds value of one claim row."""
    rows = claims[claims["claim"] == claim]
    rows = rows[rows["env"].isna()] if env is None else rows[rows["env"] == env]
    assert len(rows) == 1
    return rows["holds"].iloc[0]


# ----------------------------------------------------------------------------------------------
# The paper's numbers
# ----------------------------------------------------------------------------------------------


def test_paper_table_loads_with_its_standard_errors():
    paper = load_paper_results()
    assert list(paper.columns) == list(PAPER_COLUMNS) and len(paper) == 15
    assert is_reference(paper) and not is_reference(ours_from_paper())
    qsnn20 = paper[(paper["env"] == 20) & (paper["agent"] == "qsnn")].iloc[0]
    assert qsnn20[["sr", "sr_se", "spl", "pl", "tr_se"]].tolist() == [0.96, 0.0197, 0.8933, 17.1272, 0.0135]
    mlp40 = paper[(paper["env"] == 40) & (paper["agent"] == "mlp")].iloc[0]
    assert (mlp40["sr"], mlp40["sr_se"], mlp40["tr"], mlp40["tr_se"]) == (0.77, 0.0423, 0.0607, 0.0082)
    assert sorted(paper["env"].unique()) == [20, 30, 40] and (paper["n_episodes"] == 100).all()


def test_paper_sr_errors_are_those_of_100_bernoulli_episodes():
    paper = load_paper_results()
    expected = [round(math.sqrt(sr * (1 - sr) / 99), 4) for sr in paper["sr"]]
    assert paper["sr_se"].tolist() == pytest.approx(expected, abs=1e-12)


def test_paper_table_matches_the_tex_source():
    source = next((path for path in PAPER_TEX if path.exists()), None)
    if source is None:
        pytest.skip("the paper's .tex is not in this checkout")
    text = source.read_text(encoding="utf-8").split(r"\label{tab:main_results}")[1].split(r"\end{tabular}")[0]
    printed, env = [], None
    for line in text.splitlines():
        if match := re.search(r"multirow\{5\}\{\*\}\{(\d+)", line):
            env = int(match.group(1))
        if (match := re.match(r"\s*& (\S+)\s*&", line)) and match.group(1) in PAPER_NAMES:
            numbers = [float(x) for pair in re.findall(r"(\d+\.\d+) \$\\pm\$ (\d+\.\d+)", line) for x in pair]
            printed.append([env, PAPER_NAMES[match.group(1)], *numbers])
    columns = list(PAPER_COLUMNS[:-1])
    pd.testing.assert_frame_equal(
        load_paper_results()[columns].astype({"agent": object}),
        pd.DataFrame(printed, columns=columns),
        check_dtype=False,
    )


def test_paper_hardware_episode():
    assert PAPER_HARDWARE["backend"] == "ibm_fez" and PAPER_HARDWARE["shots"] == 1024
    assert [PAPER_HARDWARE[key] for key in ("success", "spl", "pl", "tr")] == [1, 0.8189, 19.75, 0.692]
    with pytest.raises(TypeError):
        PAPER_HARDWARE["spl"] = 1.0  # type: ignore[index]


# ----------------------------------------------------------------------------------------------
# versus_paper
# ----------------------------------------------------------------------------------------------


def row(env: int, agent: str, **values: float) -> dict:
    base = {"env": env, "agent": agent, "sr": 0.5, "sr_se": 0.1, "spl": 0.5, "spl_se": 0.1,
            "pl": 10.0, "pl_se": 1.0, "tr": 0.2, "tr_se": 0.0}  # fmt: skip
    return base | values


def test_versus_paper_by_hand():
    ours = pd.DataFrame([
        row(20, "qsnn", sr=0.90, sr_se=0.03, spl=0.5, spl_se=math.nan, pl=20.0, pl_se=3.0, tr=0.2, tr_se=0.0),
        row(20, "extra"),
    ])  # fmt: skip
    paper = pd.DataFrame([row(20, "qsnn", sr=0.96, sr_se=0.04, spl=0.6, spl_se=0.01, pl=10.0, pl_se=4.0)])
    table = versus_paper(ours, paper)
    assert list(table.columns) == list(VERSUS_COLUMNS)
    assert table["metric"].tolist() == ["sr", "spl", "pl", "tr"] and set(table["agent"]) == {"qsnn"}
    by_metric = table.set_index("metric")
    # SR: -0.06 / sqrt(0.03² + 0.04²) = -0.06 / 0.05 = -1.2 -> agrees.
    assert by_metric.at["sr", "difference"] == pytest.approx(-0.06)
    assert by_metric.at["sr", "combined_se"] == pytest.approx(0.05)
    assert by_metric.at["sr", "z"] == pytest.approx(-1.2)
    assert by_metric.at["sr", "verdict"] == "agrees"
    # PL: 10 / sqrt(3² + 4²) = 2 exactly -> differs (|z| < 2 is needed to agree).
    assert (by_metric.at["pl", "z"], by_metric.at["pl", "verdict"]) == (2.0, "differs")
    assert math.isnan(by_metric.at["spl", "z"]) and by_metric.at["spl", "verdict"] == "undetermined"
    assert (by_metric.at["tr", "z"], by_metric.at["tr", "verdict"]) == (0.0, "agrees")


def test_the_comparison_with_the_paper_reads_the_papers_protocol():
    """A main table whose headline is masked is compared, and its claims checked, on its unmasked
    columns (the paper's π over all five actions)."""
    ours = ours_from_paper()
    for metric in ("sr", "spl", "pl", "tr"):
        for suffix in ("", "_se"):
            ours[f"{metric}_unmasked{suffix}"] = ours[f"{metric}{suffix}"]
    ours["protocol"], ours["sr"], ours["sr_se"] = "masked", 0.0, 0.001
    table = versus_paper(ours)
    assert (table["difference"] == 0).all() and (table["verdict"] == "agrees").all()
    assert paper_claims(ours)["holds"].equals(paper_claims(ours_from_paper())["holds"])


def test_versus_paper_against_the_paper_file_and_refuses_the_paper_as_ours():
    ours = set_values(ours_from_paper(), 40, "mlp", sr=0.97, sr_se=0.0171)
    table = versus_paper(ours)
    assert len(table) == 60
    assert (table["verdict"] == "differs").sum() == 1
    mlp40 = table[(table["env"] == 40) & (table["agent"] == "mlp") & (table["metric"] == "sr")].iloc[0]
    assert mlp40["z"] == pytest.approx(0.2 / math.sqrt(0.0171**2 + 0.0423**2))
    with pytest.raises(ArtefactError, match="reference"):
        versus_paper(load_paper_results())
    with pytest.raises(ArtefactError, match="lacks column"):
        versus_paper(ours.drop(columns="tr_se"))


# ----------------------------------------------------------------------------------------------
# paper_claims
# ----------------------------------------------------------------------------------------------


def test_the_papers_own_numbers_satisfy_every_claim():
    claims = paper_claims(ours_from_paper())
    assert list(claims.columns) == list(CLAIM_COLUMNS)
    assert claims["claim"].tolist() == ["a"] * 3 + ["b"] + ["c"] * 3 + ["d"] * 3
    assert claims["holds"].all()
    assert "mean rank is 1.25" in claims["detail"].iloc[0]


def seeds_from(table: pd.DataFrame, n_seeds: int = 5) -> pd.DataFrame:
    """A seed summary (one protocol's rows) whose seed means and SEs over seeds are ``table``'s metrics."""
    columns = {"env": "env", "agent": "agent"} | {m: f"{m}_mean" for m in ("sr", "spl", "pl", "tr")}
    columns |= {f"{m}_se": f"{m}_se" for m in ("sr", "spl", "pl", "tr")}
    return table[list(columns)].rename(columns=columns).assign(n_seeds=n_seeds, protocol="unmasked")


def test_with_several_seeds_the_claims_rest_on_the_seed_means():
    run = ours_from_paper()  # the reported run: every claim holds
    means = set_values(ours_from_paper(), 20, "snn", sr=0.99, spl=0.95, pl=16.0, tr=0.1)
    claims = paper_claims(run, seeds_from(means))
    assert not holds(claims, "a", 20) and (claims["basis"] == "the means over 5 training seeds").all()
    assert "behind SNN" in claims["detail"].iloc[0]
    one_seed = paper_claims(run, seeds_from(means, n_seeds=1))
    assert one_seed["holds"].all() and (one_seed["basis"] == REPORTED_RUN).all()
    assert paper_claims(run)["holds"].equals(one_seed["holds"])
    with pytest.raises(ArtefactError, match=r"seed summary lacks column\(s\) \['sr_se'\]"):
        paper_claims(run, seeds_from(means).drop(columns="sr_se"))


def test_claim_a_fails_when_snn_leads_everywhere():
    ours = set_values(ours_from_paper(), 20, "snn", sr=0.99, spl=0.95, pl=16.0, tr=0.1)
    claims = paper_claims(ours)
    assert not holds(claims, "a", 20) and holds(claims, "a", 30)
    assert "behind SNN" in claims["detail"].iloc[0]


def test_claim_a_holds_for_a_tie():
    ours = set_values(ours_from_paper(), 20, "snn", sr=0.96, spl=0.8933, pl=17.1272, tr=0.2282)
    assert holds(paper_claims(ours), "a", 20)


def test_claim_b_fails_when_dense_agents_hold_up_better():
    ours = ours_from_paper()
    for agent, sr in (("snn", 0.80), ("qsnn", 0.85), ("mlp", 0.95), ("qmlp", 0.95)):
        set_values(ours, 40, agent, sr=sr)
    assert not holds(paper_claims(ours), "b")


def test_claim_b_needs_both_a_smaller_drop_and_a_higher_final_sr():
    ours = ours_from_paper()
    for agent, small, large in (("snn", 0.95, 0.96), ("qsnn", 0.96, 0.96), ("mlp", 0.5, 0.9), ("qmlp", 0.5, 0.9)):
        set_values(ours, 20, agent, sr=small)
        set_values(ours, 40, agent, sr=large)
    claims = paper_claims(ours)  # spiking ends higher (0.96 > 0.9) but the dense pair gained more
    assert not holds(claims, "b")
    assert "+0.005" in claims[claims["claim"] == "b"]["detail"].iloc[0]


def test_claim_b_is_not_checkable_with_one_size():
    ours = ours_from_paper()
    claims = paper_claims(ours[ours["env"] == 20])
    assert pd.isna(holds(claims, "b"))
    assert claims[claims["claim"] != "b"]["holds"].all()


def test_claim_c_within_and_beyond_one_combined_se():
    # 30x30: combined SR SE sqrt(0.0171² + 0.0141²) = 0.0222.
    ours = set_values(ours_from_paper(), 30, "qsnn", sr=0.96)  # -0.020: within
    assert holds(paper_claims(ours), "c", 30)
    ours = set_values(ours_from_paper(), 30, "qsnn", sr=0.95)  # -0.030: beyond
    claims = paper_claims(ours)
    assert not holds(claims, "c", 30) and holds(claims, "c", 20)
    ours = set_values(ours_from_paper(), 40, "qsnn", spl=0.85)  # SPL -0.035 beyond sqrt(0.0105² + 0.0137²) = 0.0173
    assert not holds(paper_claims(ours), "c", 40)


@pytest.mark.parametrize(
    "values",
    [{"sr": 0.92}, {"pl": 27.0}, {"tr": 0.29}],
    ids=["sr-not-competitive", "pl-not-longer", "tr-not-highest"],
)
def test_claim_d_fails_on_each_of_its_parts(values):
    # 30x30: best SR 0.99 is the Q-table's own; with 0.92 the best is 0.98, 0.06 away.
    ours = set_values(ours_from_paper(), 30, "qtable", **values)
    claims = paper_claims(ours)
    assert not holds(claims, "d", 30) and holds(claims, "d", 20)


def test_claim_d_sr_within_the_tolerance():
    ours = set_values(ours_from_paper(), 30, "qtable", sr=0.93)  # best 0.98, exactly 0.05 below
    assert holds(paper_claims(ours), "d", 30)


def test_claim_d_says_so_when_the_qtable_never_succeeds():
    ours = set_values(ours_from_paper(), 30, "qtable", sr=0.0, pl=math.nan)
    claims = paper_claims(ours)
    detail = claims[(claims["claim"] == "d") & (claims["env"] == 30)]["detail"].iloc[0]
    assert not holds(claims, "d", 30)
    assert "PL undefined (no successful episode)" in detail and "nan" not in detail


def test_claims_without_the_agents_they_need_are_not_checkable():
    ours = ours_from_paper()
    claims = paper_claims(ours[ours["agent"].isin(["mlp", "qmlp"])])
    assert claims["holds"].isna().all()
    assert claims["detail"].str.contains("lacks|needs").all()


# ----------------------------------------------------------------------------------------------
# LaTeX
# ----------------------------------------------------------------------------------------------


def test_latex_escape():
    assert latex_escape("a_b & 50% #1 {x} ~ ^ \\ <> $ |") == (
        r"a\_b \& 50\% \#1 \{x\} \textasciitilde{} \textasciicircum{} \textbackslash{} "
        r"\textless{}\textgreater{} \$ \textbar{}"
    )


def test_versus_paper_latex():
    ours = set_values(ours_from_paper(), 40, "mlp", sr=0.97, sr_se=0.0171)
    text = versus_paper_latex(versus_paper(ours))
    assert text.startswith(r"\begin{tabular}") and text.rstrip().endswith(r"\end{tabular}")
    assert r"\toprule" in text and r"\bottomrule" in text and text.count(r"\midrule") == 3
    assert text.count(r"\\") == 61  # the header and 60 rows
    assert r" & MLP & SR & 0.970 $\pm$ 0.0171 & 0.770 $\pm$ 0.0423 & $+0.2000$ & $+4.38$ & differs \\" in text
    assert r"20$\times$20 & Q-Table & SR & 0.930 $\pm$ 0.0256" in text


def test_versus_paper_latex_escapes_unknown_agents():
    ours = pd.DataFrame([row(20, "my_agent")])
    text = versus_paper_latex(versus_paper(ours, pd.DataFrame([row(20, "my_agent")])))
    assert r"my\_agent" in text


def test_claims_latex():
    ours = ours_from_paper()
    ours = set_values(ours[ours["env"] == 20].copy(), 20, "snn", sr=0.99, spl=0.95, pl=16.0, tr=0.1)
    text = claims_latex(paper_claims(ours))
    assert r"\toprule" in text and r"\bottomrule" in text
    assert "does not hold" in text and "not checkable" in text and "& all &" in text
    assert "(a) QSNN has the best overall trade-off" in text and "20$\\times$20" in text


def test_agent_comparison_latex():
    frames = {
        (20, "qsnn", 0): pd.DataFrame({"seed": range(10), "success": [True] * 10, "spl": [0.8] * 10}),
        (20, "snn", 0): pd.DataFrame(
            {"seed": range(10), "success": [True] * 8 + [False] * 2, "spl": [0.5] * 8 + [0.0] * 2}
        ),
    }  # fmt: skip
    text = agent_comparison_latex(compare_agents(frames, n_resamples=500))
    assert r"20$\times$20 & QSNN vs SNN & SR & $+0.200$" in text
    assert "McNemar & 0.500" in text  # b = 2, c = 0: p = 2 / 4
    assert "paired bootstrap" in text and text.count("--") == 2  # one training seed: no seed interval
