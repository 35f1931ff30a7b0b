"""The report's number macros: names, values as the tables print them, and the file."""

from __future__ import annotations

import math
import re

import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st

from qspirl.evaluation.stats import COMPARISON_COLUMNS
from qspirl.report.macros import (
    circuit_macros,
    comparison_macros,
    hardware_macros,
    macro,
    main_macros,
    method_macros,
    noisy_macros,
    paper_macros,
    report_numbers,
    run_macros,
    spelled,
)
from qspirl.report.tables import MAIN_COLUMNS

RUN = {"envs": [20, 30, 40], "agents": ["qtable", "qsnn"], "train_episodes": 800, "train_seeds": [1, 2, 3],
       "validation_seeds": list(range(1000, 1100)), "test_seeds": list(range(2000, 2100)), "threshold": 0.95,
       "max_steps": [300, 300, 300], "trajectory_agent": "qsnn"}  # fmt: skip


def main_table() -> pd.DataFrame:
    """QSNN at 20x20 as in the paper over two seeds, and a Q-table without a successful episode."""
    rows = [
        {"env": 20, "agent": "qsnn", "sr": 0.96, "sr_se": 0.019694638, "spl": 0.89334, "spl_se": 0.0192,
         "pl": 17.12724, "pl_se": 0.11651, "tr": 0.2282, "tr_se": 0.0135, "n_episodes": 100, "n_success": 96,
         "config": "fmax100-T10", "seed": 1, "below_threshold": False, "n_seeds": 2,
         "sr_seed_mean": 0.95, "sr_seed_low": 0.8229, "sr_seed_high": 1.0771,
         **{f"{m}_seed_{part}": math.nan for m in ("spl", "pl", "tr") for part in ("mean", "low", "high")}},
        {"env": 20, "agent": "qtable", "sr": 0.0, "sr_se": 0.0, "spl": 0.0, "spl_se": 0.0, "pl": math.nan,
         "pl_se": math.nan, "tr": math.nan, "tr_se": math.nan, "n_episodes": 100, "n_success": 0,
         "config": "tabular", "seed": 1, "below_threshold": True, "n_seeds": 1,
         **{f"{m}_seed_{part}": math.nan for m in ("sr", "spl", "pl", "tr") for part in ("mean", "low", "high")}},
    ]  # fmt: skip
    return pd.DataFrame(rows, columns=list(MAIN_COLUMNS))


def comparison_table() -> pd.DataFrame:
    rows = [
        {"env": 20, "agent_a": "qsnn", "agent_b": "snn", "metric": "sr", "delta": 0.1, "p": 0.0004},
        {"env": 20, "agent_a": "qsnn", "agent_b": "snn", "metric": "spl", "delta": -0.01234, "p": 0.25},
        {"env": 40, "agent_a": "qmlp", "agent_b": "mlp", "metric": "sr", "delta": math.nan, "p": math.nan},
    ]
    return pd.DataFrame(rows).reindex(columns=list(COMPARISON_COLUMNS))


def claims_table() -> pd.DataFrame:
    holds = pd.array([True, False, True, pd.NA], dtype="boolean")
    return pd.DataFrame({"claim": ["a", "b", "c", "d"], "holds": holds, "basis": "the means over 5 training seeds"})


# ----------------------------------------------------------------------------------------------
# Names
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("number", "words"),
    [(0, "zero"), (4, "four"), (13, "thirteen"), (20, "twenty"), (25, "twentyfive"), (30, "thirty"),
     (40, "forty"), (100, "onehundred"), (110, "onehundredten"), (125, "onehundredtwentyfive"),
     (999, "ninehundredninetynine")],
)  # fmt: skip
def test_spelled(number, words):
    assert spelled(number) == words


def test_spelled_refuses_what_it_cannot_name():
    for number in (-1, 1000):
        with pytest.raises(ValueError, match="0..999"):
            spelled(number)


@given(st.integers(0, 999), st.integers(0, 999))
def test_spelled_is_letters_only_and_one_to_one(a, b):
    assert re.fullmatch("[a-z]+", spelled(a))
    assert (spelled(a) == spelled(b)) == (a == b)


def test_macro_names_are_tex_control_words():
    assert macro("qsnnSRtwenty", "0.960") == r"\newcommand{\qsnnSRtwenty}{0.960}"
    for bad in ("qsnnSR20", "qsnn_sr", ""):
        with pytest.raises(ValueError, match="letters only"):
            macro(bad, "1")


# ----------------------------------------------------------------------------------------------
# Values
# ----------------------------------------------------------------------------------------------


def test_main_macros_print_as_the_main_table_does():
    macros = main_macros(main_table())
    assert macros["qsnnSRtwenty"] == "0.960" and macros["qsnnSRSEtwenty"] == "0.0197"
    assert macros["qsnnSPLtwenty"] == "0.8933" and macros["qsnnPLtwenty"] == "17.1272"
    assert macros["qsnnSRseedstwenty"] == "0.950 [0.823, 1.077]"
    assert macros["qsnnPLseedstwenty"] == "--"
    assert macros["qtablePLtwenty"] == macros["qtableTRSEtwenty"] == "--"
    assert macros["qtableSRseedstwenty"] == "--"  # no seed summary values at all
    assert macros["qsnnConfigtwenty"] == r"\texttt{fmax100-T10}"
    assert len(macros) == 2 * (4 * 3 + 1)


def test_comparison_macros():
    macros = comparison_macros(comparison_table())
    assert macros["qsnnvssnnSRdeltatwenty"] == "$+0.100$" and macros["qsnnvssnnSRptwenty"] == "$<$0.001"
    assert macros["qsnnvssnnSPLdeltatwenty"] == "$-0.0123$" and macros["qsnnvssnnSPLptwenty"] == "0.250"
    assert macros["qmlpvsmlpSRdeltaforty"] == macros["qmlpvsmlpSRpforty"] == "--"
    assert (macros["nPairedTests"], macros["nSignificant"]) == ("3", "1")


def test_paper_macros_count_verdicts_and_claims():
    versus = pd.DataFrame({"verdict": ["agrees", "agrees", "differs", "undetermined", "agrees"]})
    macros = paper_macros(versus, claims_table())
    assert macros == {
        "vsPaperRows": "5", "vsPaperAgree": "3", "vsPaperDiffer": "1", "vsPaperUndetermined": "1",
        "claimsChecked": "3", "claimsHold": "2", "claimsFail": "1", "claimsUncheckable": "1",
        "claimsBasis": "the means over 5 training seeds",
    }  # fmt: skip


def test_hardware_macros_beside_the_papers_episode():
    metrics = {"backend": "fake_fez", "shots": 1024, "seed": 2000, "steps": 19, "outcome": "out_of_bounds",
               "sr": 0.0, "spl": 0.0, "pl": 19.75, "tr": 0.6923, "action_agreement": 0.95}  # fmt: skip
    macros = hardware_macros(metrics)
    assert macros["hwBackend"] == r"\texttt{fake\_fez}" and macros["hwOutcome"] == "out of bounds"
    assert (macros["hwSR"], macros["hwSPL"], macros["hwPL"], macros["hwTR"]) == ("0", "0.0000", "19.75", "0.692")
    assert (macros["paperHwSPL"], macros["paperHwPL"], macros["paperHwTR"]) == ("0.8189", "19.75", "0.692")
    assert hardware_macros({})["hwSPL"] == "--"


def test_circuit_macros_before_and_after_transpilation():
    metrics = {"backend": "fake_fez", "n_parameters": 152, "logical_depth": 75, "transpiled_depth": 1119,
               "two_qubit_gates": 204, "optimization_level": 1}  # fmt: skip
    macros = circuit_macros(metrics)
    assert (macros["circuitBackend"], macros["circuitBackendId"]) == (r"\texttt{fake\_fez}", "fake_fez")
    assert (macros["circuitDepth"], macros["circuitTwoQubit"], macros["circuitParameters"]) == ("1119", "204", "152")
    assert circuit_macros({})["circuitDepth"] == "--"


def test_noisy_macros_name_each_condition():
    summary = pd.DataFrame({"condition": ["exact", "device_noise"], "sr": [0.96, 0.9], "sr_se": [0.0197, 0.03],
                            "spl": [0.89, 0.8], "spl_se": [0.02, 0.03], "pl": [17.1, math.nan],
                            "pl_se": [0.1, math.nan], "tr": [0.2, 0.3], "tr_se": [0.01, 0.02],
                            "n_states": [2560, 2560]})  # fmt: skip
    macros = noisy_macros(summary)
    assert (macros["noisySRexact"], macros["noisySRSEdevicenoise"], macros["noisyPLdevicenoise"]) == (
        "0.960", "0.0300", "--",
    )  # fmt: skip
    assert macros["noisyStates"] == "all 2560" and len(macros) == 2 * 4 * 2 + 1
    assert noisy_macros(summary.assign(n_states=[2560, 64]))["noisyStates"] == "64 of the 2560"


def test_run_and_method_macros():
    macros = run_macros(RUN)
    assert macros["envSizes"] == r"20$\times$20, 30$\times$30 and 40$\times$40" and macros["nEnvs"] == "3"
    assert macros["agentNames"] == "Q-Table and QSNN" and macros["trajectoryAgent"] == "QSNN"
    assert (macros["trainSeeds"], macros["nTrainSeeds"], macros["maxSteps"]) == ("1, 2 and 3", "3", "300")
    assert (macros["validationSeeds"], macros["nTestSeeds"]) == ("1000--1099", "100")
    assert macros["selectionThreshold"] == "0.95"
    assert run_macros({**RUN, "train_seeds": [7]})["trainSeeds"] == "7"
    method = method_macros()
    assert (method["nStates"], method["nActions"], method["nQubits"], method["nLayers"]) == ("2560", "5", "8", "3")
    assert (method["confidenceLevel"], method["zAgrees"], method["paperTestEpisodes"]) == (r"95\%", "2", "100")


# ----------------------------------------------------------------------------------------------
# The file
# ----------------------------------------------------------------------------------------------


def test_report_numbers_defines_every_macro_once():
    versus = pd.DataFrame({"verdict": ["agrees"]})
    text = report_numbers(RUN, main_table(), comparison_table(), versus, claims_table(), commit="abc123-dirty")
    lines = text.splitlines()
    assert lines[0].startswith("% Generated by the numbers rule")
    names = [re.fullmatch(r"\\newcommand\{\\([A-Za-z]+)\}\{.*\}", line).group(1) for line in lines[1:]]
    assert len(names) == len(set(names))
    assert r"\newcommand{\gitCommit}{\texttt{abc123-dirty}}" in lines
    assert r"\newcommand{\qsnnSRtwenty}{0.960}" in lines and "hwSPL" not in names
    metrics = ("sr", "sr_se", "spl", "spl_se", "pl", "pl_se", "tr", "tr_se")
    noisy = pd.DataFrame({"condition": ["exact"], **{key: [0.5] for key in metrics}, "n_states": [2560]})
    with_hardware = report_numbers(
        RUN,
        main_table(),
        comparison_table(),
        versus,
        claims_table(),
        hardware={"spl": 1},
        noisy=noisy,
        circuit={"transpiled_depth": 7},
    )
    assert r"\newcommand{\circuitDepth}{7}" in with_hardware.splitlines()
    assert r"\newcommand{\hwSPL}{1.0000}" in with_hardware.splitlines()
    assert r"\newcommand{\noisySRexact}{0.500}" in with_hardware.splitlines()
    assert r"\newcommand{\gitCommit}{\texttt{unknown}}" in with_hardware.splitlines()
