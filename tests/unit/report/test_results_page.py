"""docs/results.md's cells and its refusal of a run that is not there (the page itself is checked on the
smoke run's artefacts in test_workflow.py)."""

from __future__ import annotations

import math
from dataclasses import replace

import pandas as pd
import pytest

from qspirl.errors import ArtefactError
from qspirl.report.paper_results import load_paper_results
from qspirl.report.results_page import (
    README_MARKERS,
    RunResults,
    figure_names,
    headline_section,
    interval,
    ledger_section,
    load_run,
    mean_interval,
    mean_se_cell,
    number,
    place_figures,
    readme_block,
    search_section,
    several_seeds,
    table,
    update_readme,
)


def test_cells_are_rounded_and_missing_values_are_dashes():
    assert number(0.9449, 2) == "0.94" and number(math.nan, 2) == "–" and number(None, 3) == "–"
    assert mean_se_cell({"sr": 0.92, "sr_se": 0.0271}, "sr") == "0.92 ± 0.027"
    assert mean_se_cell({"pl": 19.344, "pl_se": math.nan}, "pl") == "19.34"
    assert mean_se_cell({"spl_masked": 0.8, "spl_masked_se": 0.01}, "spl", "_masked") == "0.800 ± 0.010"
    assert interval(0.7, 0.98, 2) == "[0.70, 0.98]" and interval(math.nan, 1.0, 2) == "–"


def test_a_mean_without_an_interval_stands_alone():
    assert mean_interval(0.8, 0.7, 0.9, 2) == "0.80 [0.70, 0.90]"
    assert mean_interval(0.8, math.nan, math.nan, 2) == "0.80" and mean_interval(None, None, None, 2) == "–"


def test_the_ledger_default_row_has_dashes_where_it_has_no_value_or_difference():
    nan = math.nan
    row = {"switch": "(default)", "value": "", "env": 20, "agent": "snn", "n_seeds": 3}
    row |= {"sr_mean": 0.77, "sr_low": 0.632, "sr_high": 0.908}
    row |= {f"delta_{m}_{k}": nan for m in ("sr", "spl") for k in ("mean", "low", "high")}
    empty = pd.DataFrame()
    run = RunResults(main=empty, versus=empty, claims=empty, comparison=empty, meta={}, ledger=pd.DataFrame([row]))
    assert "| `(default)` | – | 20 | SNN | 3 | 0.770 [0.632, 0.908] | – | – |" in ledger_section(run)


def test_a_table_has_a_header_rule_and_one_line_per_row():
    assert table(["a", "b"], [[1, "x"], [2, "y"]]) == ["| a | b |", "|---|---|", "| 1 | x |", "| 2 | y |"]


def test_figures_are_named_per_env_and_backend():
    main = pd.DataFrame({"env": [20, 30, 20]})
    empty = pd.DataFrame()
    run = RunResults(main=main, versus=empty, claims=empty, comparison=empty, meta={}, hardware={"fake_fez": {}})
    names = figure_names(run)
    assert {"training_curves_20.png", "training_curves_30.png", "noisy_eval_fake_fez.png"} <= set(names)
    assert "20×20 QSNN" in names["noisy_eval_fake_fez.png"] and "{" not in "".join(names.values())


def test_a_run_that_is_not_there_names_the_command_that_makes_it(tmp_path):
    with pytest.raises(ArtefactError, match=r"main_results.parquet is missing: run `make paper` first"):
        load_run(tmp_path / "results")


def two_seed_run(meta: dict | None = None) -> RunResults:
    """Two agents of 20×20, two training seeds each; unmasked, the Q-table's SR interval holds the paper's,
    masked, both agents' SR intervals and the MLP's SPL interval do."""
    paper = load_paper_results().set_index(["env", "agent"])
    sr, mlp_sr, mlp_spl = paper.at[(20, "qtable"), "sr"], paper.at[(20, "mlp"), "sr"], paper.at[(20, "mlp"), "spl"]
    main = pd.DataFrame({"env": [20, 20], "agent": ["qtable", "mlp"], "protocol": ["unmasked"] * 2, "n_seeds": [2, 2]})
    nan = float("nan")
    summary = pd.DataFrame(
        {
            "env": [20] * 4,
            "agent": ["qtable", "mlp"] * 2,
            "protocol": ["unmasked", "unmasked", "masked", "masked"],
            "n_seeds": [2] * 4,
            "sr_mean": [sr, 0.1, sr, mlp_sr],
            "sr_low": [sr - 0.05, 0.05, sr - 0.01, mlp_sr - 0.02],
            "sr_high": [sr + 0.05, 0.15, sr + 0.01, mlp_sr + 0.02],
            "spl_mean": [0.5, 0.1, 0.5, mlp_spl],
            "spl_low": [nan, 0.05, nan, mlp_spl - 0.1],
            "spl_high": [nan, 0.15, nan, mlp_spl + 0.1],
        }
    )
    seeds = pd.DataFrame(
        {
            "env": [20] * 8,
            "agent": ["qtable", "qtable", "mlp", "mlp"] * 2,
            "protocol": ["unmasked"] * 4 + ["masked"] * 4,
            "train_seed": [1, 2, 1, 2] * 2,
            "sr": [0.9, 0.8, 0.1, 0.2, 0.95, 0.85, 0.9, 0.9],
        }
    )
    return RunResults(
        main=main, versus=None, claims=None, comparison=None, meta=meta or {}, seeds=seeds, seed_summary=summary
    )


def test_with_several_seeds_the_headline_is_the_seed_means_beside_the_paper():
    lines = headline_section(two_seed_run())
    assert lines[0] == "## The headline: means over training seeds"
    assert "Under the unmasked policy the paper's SR lies in 1 of 2 intervals, its SPL in 0 of 2" in lines[2]
    assert "under the masked policy: SR in 2, SPL in 1." in lines[2]
    rows = [line for line in lines if line.startswith("| 20 |")]
    assert rows[0].count("✓") == 2 and rows[0].endswith("| 0.90 | 0.80 |")  # the unmasked seeds' SR
    cells = [cell.strip() for cell in rows[1].split("|")[1:-1]]
    assert [cells[i] for i in (5, 8, 10, 12)] == ["✗", "✗", "✓", "✓"]  # the MLP: out unmasked, in masked
    assert rows[1].endswith("| 0.10 | 0.20 |")
    assert lines[4].startswith("| env | agent | seeds | SR | paper SR | in | SPL | paper SPL | in | SR masked | in |")
    assert lines[4].endswith("| SPL masked | in | SR seed 1 | SR seed 2 |")


def test_the_search_section_ranks_the_papers_configuration_and_sets_the_winner_beside_the_papers():
    paper = load_paper_results().set_index(["env", "agent"])
    ranking = pd.DataFrame({
        "env": [20, 20, 20, 20], "agent": ["snn", "snn", "snn", "mlp"], "rank": [1, 2, 3, 1],
        "config": ["a", "b", "c", "act-relu"], "passed": [True, True, False, False],
        "selected": [True, False, False, True], "paper_choice": [False, True, False, True],
        "sr": [0.97, 0.96, 0.5, 0.9], "pl": [17.0, 18.25, 12.0, 20.0],
        "num_steps": [10, 5, 10, None], "dt": [0.005, 0.005, 0.005, None],
    })  # fmt: skip
    main = pd.DataFrame({"env": [20, 20], "agent": ["snn", "mlp"], "sr": [0.93, 0.9], "spl": [0.812, 0.7]})
    empty = pd.DataFrame()
    run = RunResults(main=main, versus=empty, claims=empty, comparison=empty, meta={}, ranking=ranking)
    lines = search_section(run)
    theirs = f"{paper.at[(20, 'snn'), 'sr']:.2f} / {paper.at[(20, 'snn'), 'spl']:.3f}"
    assert f"| 20 | SNN | 3 | 2 | `a` | 0.97 / 17.00 | 0.93 / 0.812 | {theirs} | 2 (0.96 / 18.25) |" in lines
    assert not any("| MLP |" in line for line in lines)  # one candidate: nothing was searched
    assert "| `num_steps` = 5 | 1 | 0.960 | 1 | 2 |" in lines and "| `num_steps` = 10 | 2 | 0.735 | 1 | 1 |" in lines
    assert not any("`dt`" in line for line in lines)  # the same value in every config
    single = RunResults(main=main, versus=empty, claims=empty, comparison=empty, meta={}, ranking=ranking.iloc[3:])
    assert search_section(single) == [] and search_section(RunResults(main, empty, empty, empty, {})) == []


def test_the_readme_block_is_the_headline_table_and_only_it_is_rewritten(tmp_path):
    run = two_seed_run(
        {
            "git_commit": "0123456789",
            "numerics": {"cpu_model": "a test CPU", "cpu_id": "Vendor family 1 model 2 stepping 3"},
        }
    )
    readme = tmp_path / "README.md"
    begin, end = README_MARKERS
    readme.write_text(f"# title\n\n{begin}\nold table\n{end}\n\nafter\n")
    update_readme(readme, run)
    text = readme.read_text()
    assert text.startswith(f"# title\n\n{begin}\n") and text.endswith(f"\n{end}\n\nafter\n") and "old" not in text
    block = readme_block(run)
    assert (
        "at commit `0123456`" in block[0]
        and "a test CPU (Vendor family 1 model 2 stepping 3)" in block[0]
        and "SR lies in 1 of 2" in block[0]
    )
    assert "under the unmasked policy (the paper's) and the masked policy;" in block[0]
    masked = two_seed_run()
    masked.main["protocol"] = "masked"
    assert "under the masked policy and the unmasked policy (the paper's);" in readme_block(masked)[0]
    assert "\n".join(block) in text and block[2:] == headline_section(run)[4:-1]
    update_readme(readme, run)
    assert readme.read_text() == text  # rewriting is idempotent


def test_a_readme_without_the_block_or_a_one_seed_run_is_refused(tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text("# title\n")
    with pytest.raises(ArtefactError, match="has no headline block: put the lines <!-- headline:begin -->"):
        update_readme(readme, two_seed_run())
    readme.write_text("\n".join(README_MARKERS) + "\n")
    one = two_seed_run()
    one.main["n_seeds"] = 1
    assert not several_seeds(replace(two_seed_run(), seed_summary=None))
    with pytest.raises(ArtefactError, match="this run trained one seed"):
        update_readme(readme, one)
    assert readme.read_text() == "\n".join(README_MARKERS) + "\n"


def test_a_second_pages_figures_link_the_first_pages_equal_ones_and_copy_the_rest(tmp_path):
    source, docs = tmp_path / "results/paper", tmp_path / "docs"
    source.mkdir(parents=True)
    for name, data in {"a.png": b"same", "b.png": b"ours", "c.png": b"new", "d.png": b"also"}.items():
        (source / name).write_bytes(data)
    (docs / "figures/search").mkdir(parents=True)
    (docs / "figures/a.png").write_bytes(b"same")
    (docs / "figures/b.png").write_bytes(b"theirs")  # same name, other bytes: this page's own
    (docs / "figures/d.png").write_bytes(b"also")
    (docs / "figures/search/d.png").write_bytes(b"also")  # a stale copy of a shared figure
    names = ["a.png", "b.png", "c.png", "d.png"]
    places = place_figures(source, names, docs, "figures/search")
    assert places == {"a.png": "figures", "b.png": "figures/search", "c.png": "figures/search", "d.png": "figures"}
    assert sorted(path.name for path in (docs / "figures/search").iterdir()) == ["b.png", "c.png"]
    assert (docs / "figures/search/b.png").read_bytes() == b"ours"
    assert (docs / "figures/b.png").read_bytes() == b"theirs"
    assert place_figures(source, names, docs, "figures") == dict.fromkeys(names, "figures")  # the first page copies all
    assert (docs / "figures/b.png").read_bytes() == b"ours" and (docs / "figures/c.png").read_bytes() == b"new"
