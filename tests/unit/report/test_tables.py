"""The paper's tables: main results as data and LaTeX, and the hyperparameter table."""

from __future__ import annotations

import math
import re

import numpy as np
import pandas as pd
import pytest

from qspirl.constants import PROTOCOLS
from qspirl.errors import ArtefactError
from qspirl.evaluation.metrics import mean_se, summarize
from qspirl.evaluation.stats import of_seed_protocol, seed_summary
from qspirl.report.paper_results import load_paper_results
from qspirl.report.tables import (
    MAIN_COLUMNS,
    SEED_COLUMNS,
    format_hparam,
    format_interval,
    format_mean_se,
    hyperparams_latex,
    main_results_latex,
    ranking_latex,
    results_table,
    seed_summary_latex,
)

AGENTS = ["qtable", "mlp", "snn", "qmlp", "qsnn"]


def paper_table(below: tuple[tuple[int, str], ...] = ()) -> pd.DataFrame:
    """The paper's main table for 20×20 and 40×40 (qspirl.report.paper_results's data) in the main-results schema."""
    paper = load_paper_results()
    rows = []
    for _, row in paper[paper["env"].isin([20, 40])].iterrows():
        env, agent = int(row["env"]), row["agent"]
        metrics = {column: row[column] for column in MAIN_COLUMNS[2:10]}
        rows.append({"env": env, "agent": agent, **metrics, "n_episodes": 100, "n_success": round(100 * row["sr"]),
                     "config": "c", "seed": 1, "below_threshold": (env, agent) in below})  # fmt: skip
    return pd.DataFrame(rows, columns=list(MAIN_COLUMNS))


def assert_balanced(tex: str) -> None:
    """Braces balance and every environment that begins ends."""
    depth = 0
    for char in tex.replace(r"\{", "").replace(r"\}", ""):
        depth += {"{": 1, "}": -1}.get(char, 0)
        assert depth >= 0
    assert depth == 0
    assert re.findall(r"\\begin\{(\w+)\}", tex) == re.findall(r"\\end\{(\w+)\}", tex)[::-1]


def row_of(tex: str, label: str) -> str:
    return next(line for line in tex.splitlines() if line.startswith(f"& {label} "))


# ----------------------------------------------------------------------------------------------
# Formatting
# ----------------------------------------------------------------------------------------------


def test_mean_and_se_as_the_paper_prints_them():
    sr, se = mean_se([1.0] * 96 + [0.0] * 4)
    assert format_mean_se(sr, se, 3, 4) == r"0.960 $\pm$ 0.0197"
    assert format_mean_se(17.12724, 0.11651, 4, 4) == r"17.1272 $\pm$ 0.1165"
    assert format_mean_se(math.nan, math.nan, 4, 4) == "--"
    assert format_mean_se(17.0, math.nan, 4, 4) == r"17.0000 $\pm$ --"


@pytest.mark.parametrize(
    ("value", "search", "text"),
    [(100, False, "100"), (100.0, False, "100"), (0.2, False, "0.20"), (0.1, False, "0.10"), (0.005, False, "0.005"),
     (0.2, True, "0.2"), (0.01, True, "0.01"), ("relu", False, "ReLU"), ("sigmoid", True, "Sigmoid")],
)  # fmt: skip
def test_hyperparameter_values_as_the_paper_prints_them(value, search, text):
    assert format_hparam(value, search) == text


# ----------------------------------------------------------------------------------------------
# The main results
# ----------------------------------------------------------------------------------------------


def both_protocols(*frames: pd.DataFrame) -> pd.DataFrame:
    """Episodes of the unmasked protocol, then of the masked one, in one frame (as play writes them)."""
    return pd.concat([frame.assign(protocol=name) for frame, name in zip(frames, PROTOCOLS, strict=True)],
                     ignore_index=True)  # fmt: skip


def test_results_table_summarises_each_env_and_agent():
    """The headline columns are the configured protocol's; every protocol's columns stand beside them."""
    rng = np.random.default_rng(0)
    frames, selections, parts = {}, {}, {}
    for env in (30, 20):
        for agent in reversed(AGENTS):
            parts[(env, agent)] = [pd.DataFrame({
                "success": rng.random(20) < 0.8, "path_length": rng.uniform(20, 30, 20),
                "shortest_path_length": np.full(20, 20.0), "turn_rate": rng.uniform(0, 0.5, 20),
            }) for _ in PROTOCOLS]  # fmt: skip
            frames[(env, agent)] = both_protocols(*parts[(env, agent)])
            selections[(env, agent)] = {"config": f"cfg-{agent}", "seed": 1, "below_threshold": agent == "mlp"}
    table = results_table(frames, selections)
    assert list(table.columns) == list(MAIN_COLUMNS)
    assert list(zip(table["env"], table["agent"], strict=False)) == [
        (env, agent) for env in (20, 30) for agent in AGENTS
    ]
    row = table.iloc[7]  # 30, snn
    unmasked, masked = (summarize(part) for part in parts[(30, "snn")])
    for key in MAIN_COLUMNS[2:12]:
        assert row[key] == pytest.approx(unmasked[key])
    for metric, suffix in (("sr", ""), ("sr", "_se"), ("spl", ""), ("pl", ""), ("tr", "_se")):
        assert row[f"{metric}_unmasked{suffix}"] == pytest.approx(unmasked[metric + suffix])
        assert row[f"{metric}_masked{suffix}"] == pytest.approx(masked[metric + suffix])
    assert row["protocol"] == "unmasked" and row["sr_masked"] != row["sr"]
    assert row["config"] == "cfg-snn" and table.loc[table["agent"] == "mlp", "below_threshold"].all()
    headline_masked = results_table(frames, selections, protocol="masked").iloc[7]
    assert headline_masked["protocol"] == "masked" and headline_masked["sr"] == pytest.approx(masked["sr"])
    assert headline_masked["sr_unmasked"] == row["sr_unmasked"]


def seed_rows(n_seeds: int = 3) -> pd.DataFrame:
    """A seed summary of QSNN and SNN at 20x20 over ``n_seeds`` seeds: unmasked SR 0.90, 0.95, 1.0, ...;
    masked SR 1.0 throughout."""
    rows = [{"env": 20, "agent": agent, "protocol": protocol, "train_seed": s,
             "sr": 1.0 if protocol == "masked" else 0.9 + 0.05 * s, "spl": 0.8, "pl": math.nan if s else 17.0,
             "tr": 0.2}
            for agent in ("qsnn", "snn") for s in range(n_seeds) for protocol in ("unmasked", "masked")]  # fmt: skip
    return seed_summary(pd.DataFrame(rows))


def unmasked_rows(n_seeds: int = 3) -> pd.DataFrame:
    """The unmasked rows of :func:`seed_rows`."""
    return of_seed_protocol(seed_rows(n_seeds), "unmasked", "seed summary")


def test_results_table_takes_its_seed_columns_from_the_seed_summary():
    frame = pd.DataFrame({"success": [True, False], "path_length": [20.0, 5.0], "shortest_path_length": [20.0, 4.0],
                          "turn_rate": [0.1, 0.9]})  # fmt: skip
    frame = both_protocols(frame, frame)
    keys = [(20, "snn"), (20, "qsnn")]
    selections = {key: {"config": "c", "seed": 1, "below_threshold": False} for key in keys}
    table = results_table({key: frame for key in keys}, selections, unmasked_rows())
    assert list(table.columns) == list(MAIN_COLUMNS) and MAIN_COLUMNS[-len(SEED_COLUMNS) :] == SEED_COLUMNS
    row = table.iloc[1]
    assert row["agent"] == "qsnn" and row["n_seeds"] == 3 and row["sr"] == 0.5
    assert (row["sr_seed_mean"], row["pl_seed_mean"]) == pytest.approx((0.95, 17.0)) and math.isnan(row["pl_seed_low"])
    alone = results_table({key: frame for key in keys}, selections).iloc[0]
    assert alone["n_seeds"] == 1 and alone["sr_seed_mean"] == 0.5 and math.isnan(alone["sr_seed_low"])
    with pytest.raises(ArtefactError, match="no row for env 20, agent snn"):
        results_table({key: frame for key in keys}, selections, unmasked_rows().iloc[:1])
    with pytest.raises(ArtefactError, match="2 rows for env 20, agent snn; pass one protocol's rows"):
        results_table({key: frame for key in keys}, selections, seed_rows())
    masked_seeds = of_seed_protocol(seed_rows(), "masked", "seed summary")
    masked = results_table({key: frame for key in keys}, selections, masked_seeds, protocol="masked").iloc[1]
    assert masked["protocol"] == "masked" and masked["sr_seed_mean"] == 1.0


def test_interval_format():
    assert format_interval(0.95, 0.8258, 1.0742, 3) == "0.950 [0.826, 1.074]"
    assert format_interval(0.95, math.nan, math.nan, 3) == "0.950"
    assert format_interval(math.nan, math.nan, math.nan, 3) == "--"


def test_a_multi_seed_main_table_gives_each_agent_a_row_of_seed_means():
    table = paper_table()
    table["n_seeds"] = 5
    for metric in ("sr", "spl", "pl", "tr"):
        table[f"{metric}_seed_mean"], table[f"{metric}_seed_low"], table[f"{metric}_seed_high"] = 0.5, 0.25, 0.75
    tex = main_results_latex(table)
    assert_balanced(tex)
    assert r"\multirow{10}{*}{20$\times$20}" in tex and tex.count("over 5 seeds") == 10
    lines = tex.splitlines()
    qsnn = lines.index(row_of(tex, "QSNN"))
    assert lines[qsnn + 1] == (r" & {\footnotesize over 5 seeds} & {\footnotesize 0.500 [0.250, 0.750]} & "
                               r"{\footnotesize 0.5000 [0.2500, 0.7500]} & {\footnotesize 0.5000 [0.2500, 0.7500]} & "
                               r"{\footnotesize 0.5000 [0.2500, 0.7500]} \\")  # fmt: skip
    assert "Second row of each model" in tex
    table["n_seeds"] = 1
    assert main_results_latex(table) == main_results_latex(paper_table())


def test_seed_summary_table():
    tex = seed_summary_latex(unmasked_rows())
    assert_balanced(tex)
    assert tex.startswith("\\begin{tabular}{llrcccc}\n\\toprule\n")
    assert row_of(tex, "QSNN") == (
        r"& QSNN & 3 & 0.950 [0.826, 1.074] & 0.8000 [0.8000, 0.8000] & 17.0000 ($n=1$) & 0.2000 [0.2000, 0.2000] \\"
    )
    assert "95\\% t-interval across seeds" in tex
    assert "The unmasked greedy protocol (the argmax over all five actions" in tex
    one = seed_summary_latex(unmasked_rows(1))
    assert row_of(one, "SNN") == r"& SNN & 1 & 0.900 & 0.8000 & 17.0000 & 0.2000 \\"
    both = seed_summary_latex(unmasked_rows(), "unmasked", of_seed_protocol(seed_rows(), "masked", "seed summary"))
    assert_balanced(both)
    assert both.startswith("\\begin{tabular}{llrcccccc}\n\\toprule\n") and "SR (masked) $\\uparrow$" in both
    assert row_of(both, "QSNN").endswith(
        r"& 0.2000 [0.2000, 0.2000] & 1.000 [1.000, 1.000] & 0.8000 [0.8000, 0.8000] \\"
    )
    assert "the last two columns: the same Q-tables under the masked one." in both
    with pytest.raises(ArtefactError, match="no masked row for env 20, agent snn"):
        seed_summary_latex(unmasked_rows(), "unmasked", of_seed_protocol(seed_rows(), "masked", "s").iloc[:1])
    masked = seed_summary_latex(of_seed_protocol(seed_rows(), "masked", "seed summary"), "masked")
    assert row_of(masked, "QSNN").startswith(r"& QSNN & 3 & 1.000 [1.000, 1.000] &") and "The masked greedy" in masked


def test_main_table_shows_the_other_protocols_sr_and_spl_beside_the_headline():
    """With both protocols in the table: two more columns, the masked SR and SPL of the same rows."""
    table = paper_table()
    table["protocol"] = "unmasked"
    table["sr_masked"], table["sr_masked_se"], table["spl_masked"], table["spl_masked_se"] = 0.5, 0.05, 0.25, 0.02
    tex = main_results_latex(table)
    assert_balanced(tex)
    assert tex.startswith("\\begin{tabular}{llcccccc}\n\\toprule\n")
    assert r"\textbf{SR (masked) $\uparrow$} & \textbf{SPL (masked) $\uparrow$} \\" in tex
    assert row_of(tex, "QMLP") == (
        r"& QMLP & 0.890 $\pm$ 0.0314 & 0.8596 $\pm$ 0.0307 & \textbf{16.4759 $\pm$ 0.1103} & 0.2670 $\pm$ 0.0192 & "
        r"0.500 $\pm$ 0.0500 & 0.2500 $\pm$ 0.0200 \\"
    )
    assert "Metrics under the unmasked greedy protocol" in tex and "under the masked protocol" in tex


def test_main_table_has_the_paper_layout_and_bold_best_values():
    tex = main_results_latex(paper_table())
    assert_balanced(tex)
    assert tex.startswith("\\begin{tabular}{llcccc}\n\\toprule\n")
    assert tex.count(r"\midrule") == 2 and tex.count(r"\bottomrule") == 1
    assert r"\multirow{5}{*}{20$\times$20}" in tex and r"\multirow{5}{*}{40$\times$40}" in tex
    # The paper's rows, bold where the paper is bold (20x20: QSNN SR, SPL, TR; QMLP PL).
    assert row_of(tex, "QSNN").endswith(
        r"& QSNN & \textbf{0.960 $\pm$ 0.0197} & \textbf{0.8933 $\pm$ 0.0192} & 17.1272 $\pm$ 0.1165 "
        r"& \textbf{0.2282 $\pm$ 0.0135} \\"
    )
    assert row_of(tex, "QMLP") == (
        r"& QMLP & 0.890 $\pm$ 0.0314 & 0.8596 $\pm$ 0.0307 & \textbf{16.4759 $\pm$ 0.1103} & 0.2670 $\pm$ 0.0192 \\"
    )
    forty = tex.split(r"40$\times$40")[1]
    assert r"& Q-Table & \textbf{0.990 $\pm$ 0.0100} & 0.8477" in forty  # a tie: both bold, as in the paper
    assert r"& QSNN & \textbf{0.990 $\pm$ 0.0100} & \textbf{0.9023 $\pm$ 0.0105} & 36.8400" in forty
    assert r"& MLP & 0.770 $\pm$ 0.0423 & 0.7600 $\pm$ 0.0418 & \textbf{33.8613 $\pm$ 0.1172} & \textbf{0.0607" in forty
    assert r"\dagger" not in tex


def test_below_threshold_agents_carry_a_dagger_and_a_note():
    tex = main_results_latex(paper_table(below=((20, "mlp"),)), threshold=0.95)
    assert_balanced(tex)
    assert r"& MLP$^\dagger$ & 0.940" in tex and tex.count(r"MLP$^\dagger$") == 1
    assert r"No candidate reached the validation threshold (SR $\geq$ 0.95)" in tex
    assert tex.index(r"\end{tabular}") < tex.index("No candidate")


def test_missing_path_length_prints_as_a_dash_and_is_never_best():
    table = paper_table()
    table.loc[0, ["pl", "pl_se", "tr", "tr_se"]] = math.nan
    tex = main_results_latex(table)
    assert row_of(tex, "Q-Table").endswith(r"& -- & -- \\")


# ----------------------------------------------------------------------------------------------
# The hyperparameter table
# ----------------------------------------------------------------------------------------------

SPIKING = {"f_max": [20, 100, 200], "num_steps": [5, 10, 15, 20, 30], "dt": [0.01, 0.05, 0.1, 0.2],
           "tau_mem": [0.01, 0.02, 0.04], "tau_syn": [0.005, 0.01, 0.02]}  # fmt: skip
SELECTED = {  # paper Table hyperparams
    (20, "snn"): (100, 10, 0.2, 0.02, 0.01), (30, "snn"): (100, 5, 0.05, 0.01, 0.005),
    (40, "snn"): (100, 20, 0.2, 0.04, 0.02), (20, "qsnn"): (100, 10, 0.1, 0.04, 0.01),
    (30, "qsnn"): (100, 20, 0.05, 0.02, 0.005), (40, "qsnn"): (200, 5, 0.01, 0.01, 0.005),
}  # fmt: skip


def paper_selections(below: tuple[tuple[int, str], ...] = ()) -> dict:
    selections = {key: {"hparams": dict(zip(SPIKING, values, strict=True)), "below_threshold": key in below}
                  for key, values in SELECTED.items()}  # fmt: skip
    for env in (20, 30, 40):
        for agent in ("mlp", "qmlp"):
            selections[(env, agent)] = {"hparams": {"activation": "relu"}, "below_threshold": (env, agent) in below}
    return selections


def test_hyperparameter_table_reproduces_the_paper():
    search = {"SNN": SPIKING, "MLP": {"activation": ["relu", "tanh", "sigmoid"]}}
    tex = hyperparams_latex([20, 30, 40], search, paper_selections())
    assert_balanced(tex)
    assert tex.startswith("\\begin{tabular}{llc|ccc|ccc}\n\\toprule\n")
    assert r"\multicolumn{3}{c|}{\textbf{Classical}} & \multicolumn{3}{c}{\textbf{Quantum}}" in tex
    assert r"\cmidrule(lr){4-6} \cmidrule(lr){7-9}" in tex
    rows = [line for line in tex.splitlines() if "$\\{" in line]
    assert rows == [
        r"\multirow{5}{*}{\textbf{SNN}} & $f_{\max}$ (Hz) & $\{20,100,200\}$ & 100 & 100 & 100 & 100 & 100 & 200 \\",
        r" & $T$ & $\{5,10,15,20,30\}$ & 10 & 5 & 20 & 10 & 20 & 5 \\",
        r" & $\Delta t$ & $\{0.01,0.05,0.1,0.2\}$ & 0.20 & 0.05 & 0.20 & 0.10 & 0.05 & 0.01 \\",
        r" & $\tau_{\mathrm{mem}}$ & $\{0.01,0.02,0.04\}$ & 0.02 & 0.01 & 0.04 & 0.04 & 0.02 & 0.01 \\",
        r" & $\tau_{\mathrm{syn}}$ & $\{0.005,0.01,0.02\}$ & 0.01 & 0.005 & 0.02 & 0.01 & 0.005 & 0.005 \\",
        r"\multirow{1}{*}{\textbf{MLP}} & Activation & $\{\mathrm{ReLU},\mathrm{Tanh},\mathrm{Sigmoid}\}$ "
        r"& ReLU & ReLU & ReLU & ReLU & ReLU & ReLU \\",
    ]
    assert r"\dagger" not in tex


def test_hyperparameter_table_marks_below_threshold_and_missing_agents():
    selections = paper_selections(below=((30, "qsnn"),))
    del selections[(20, "mlp")]
    tex = hyperparams_latex([20, 30, 40], {"SNN": SPIKING, "MLP": {"activation": ["relu"]}}, selections, 0.95)
    assert_balanced(tex)
    assert r" & $T$ & $\{5,10,15,20,30\}$ & 10 & 5 & 20 & 10 & 20$^\dagger$ & 5 \\" in tex
    assert r"Activation & $\{\mathrm{ReLU}\}$ & -- & ReLU" in tex
    assert "No candidate reached the validation threshold (SR $\\geq$ 0.95)" in tex


def test_a_family_without_agents_is_left_out():
    tex = hyperparams_latex(
        [20], {"SNN": {}, "MLP": {"activation": ["relu"]}}, {(20, "mlp"): paper_selections()[(20, "mlp")]}
    )
    assert "SNN" not in tex and r"\textbf{MLP}" in tex and "llc|c|c" in tex


def test_the_search_table_names_the_selected_config_and_the_papers_rank():
    ranking = pd.DataFrame({
        "env": [20, 20, 20, 20, 30, 30], "agent": ["snn", "snn", "snn", "mlp", "snn", "snn"],
        "rank": [1, 2, 3, 1, 1, 2], "config": ["fmax100-T5", "fmax100-T10", "f_c", "act-relu", "a", "b"],
        "passed": [True, True, False, False, False, False], "selected": [True, False, False, True, True, False],
        "paper_choice": [False, True, False, True, False, False],
        "sr": [0.97, 0.96, 0.5, 0.9, 0.6, 0.4], "pl": [17.0, 18.25, 12.0, 20.0, math.nan, 30.0],
    })  # fmt: skip
    tex = ranking_latex(ranking)
    assert_balanced(tex)
    rows = [line for line in tex.splitlines() if re.match(r"\d+\$", line)]
    assert len(rows) == 2  # the MLP had one candidate: nothing was searched
    assert rows[0].endswith(r"& SNN & 3 & 2 & \texttt{fmax100-T5} & 0.97 / 17.00 & 2 & 0.96 / 18.25 \\")
    assert rows[1].endswith(r"& SNN & 2 & 0 & \texttt{a} & 0.60 / -- & not searched & -- \\")
    assert r"\texttt{f\_c}" not in tex and "f_c" not in tex  # only the selected config is named
