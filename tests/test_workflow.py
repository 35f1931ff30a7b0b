"""The Snakemake workflow: lint and format, and the smoke pipeline end to end in a temporary copy.

The end-to-end tests (marked ``workflow``, a few minutes on two cores) run
``snakemake --cores 2 --configfile config/smoke.yaml`` once, then check every artefact and its
columns, that selection chose what the selection rule (paper §III-C) says, that the LaTeX tables parse (and compile
when pdflatex is installed) and carry the Parquet table's numbers, that the comparisons with the
paper and the report come out, that a second run has nothing to do, and that changing one agent's
candidates reruns only that agent's chain. A copy of that run then trains a second seed of the MLP
and QMLP candidates: selection over pooled seeds, the statistics across seeds, and the report
without its hardware section.
"""

from __future__ import annotations

import ast
import importlib.util
import itertools
import json
import math
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import matplotlib.image
import numpy as np
import pandas as pd
import pytest
import torch
import yaml
from pipeline_runs import ROOT, SmokeRun, copy_workflow, snakemake

from qspirl.artefacts import parquet_meta, read_json, read_parquet
from qspirl.constants import AGENT_LABELS, PROTOCOLS
from qspirl.evaluation.evaluate import EPISODE_COLUMNS
from qspirl.evaluation.metrics import of_protocol, summarize
from qspirl.evaluation.stats import COMPARISON_COLUMNS, DEFAULT_PAIRS, SEED_METRICS_COLUMNS
from qspirl.pipeline.ledger import LEDGER_COLUMNS
from qspirl.pipeline.plan import Plan
from qspirl.pipeline.validation import load_config
from qspirl.report.paper_comparison import CLAIM_COLUMNS, REPORTED_RUN, VERSUS_COLUMNS
from qspirl.report.paper_results import load_paper_results
from qspirl.report.results_page import write_results_page
from qspirl.report.tables import MAIN_COLUMNS, format_hparam, format_mean_se
from qspirl.training.qtable import load_qtable
from qspirl.training.trainer import LOG_COLUMNS

SMOKE = yaml.safe_load((ROOT / "config" / "smoke.yaml").read_text())
AGENTS = SMOKE["agents"]
ENV = SMOKE["envs"][0]
VALIDATION = list(range(SMOKE["seeds"]["validation"]["first"], SMOKE["seeds"]["validation"]["first"] + 5))
TEST = list(range(SMOKE["seeds"]["test"]["first"], SMOKE["seeds"]["test"]["first"] + 5))
BACKEND = SMOKE["hardware"]["backend"]
#: Rules whose jobs span every agent, so they rerun whenever any agent's results change.
SHARED_RULES = {"aggregate", "render_main_table", "render_hyperparams", "render_training_curves", "all",
                "seed_summary", "compare_agents", "versus_paper", "paper_claims", "numbers", "report_source",
                "report_pdf", "render_fixed_hyperparams", "ranking"}  # fmt: skip
#: The dry run's line of a bundle's training job: its env, agent and index (qspirl.pipeline.plan.Bundle.name).
TRAIN_JOB = re.compile(r"^\s*rule train_(\d+)_([a-z]+)_(\d+):$")
#: Whether the report is compiled here: as the workflow decides (report.engine: auto).
TEX_ENGINE = shutil.which("latexmk") or shutil.which("tectonic")


def planned_jobs(output: str) -> list[tuple[str, dict[str, str]]]:
    """(rule, wildcards) of every job a dry run lists, a group job's members too. A bundle's training job
    (rule train_<env>_<agent>_<index>, workflow/rules/train.smk) is listed as rule train with its env and agent."""
    jobs: list[tuple[str, dict[str, str]]] = []
    for line in output.splitlines():
        if match := TRAIN_JOB.match(line):
            jobs.append(("train", {"env": match.group(1), "agent": match.group(2)}))
        elif match := re.match(r"^\s*(?:local)?rule (\w+):$", line):
            jobs.append((match.group(1), {}))
        elif jobs and (match := re.match(r"^\s+wildcards: (.*)$", line)):
            jobs[-1][1].update(item.split("=", 1) for item in match.group(1).split(", "))
    return jobs


# ----------------------------------------------------------------------------------------------
# Static checks (seconds)
# ----------------------------------------------------------------------------------------------


def test_lint_is_clean(tmp_path):
    result = snakemake(copy_workflow(tmp_path), "--lint")
    assert result.returncode == 0, result.stdout + result.stderr
    assert "Congratulations, your workflow is in a good condition!" in result.stdout + result.stderr


def test_files_are_formatted_with_snakefmt():
    snakefmt = Path(sys.executable).parent / "snakefmt"
    if not snakefmt.exists():
        pytest.skip("snakefmt is not installed in this environment")
    result = subprocess.run([snakefmt, "--check", "Snakefile", "workflow/"], cwd=ROOT, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr


def test_default_dry_run_plans_one_chain_per_env_and_agent(tmp_path):
    """Five training seeds of one candidate per env × agent: one training bundle each, the seed study."""
    result = snakemake(copy_workflow(tmp_path), "-n")
    assert result.returncode == 0, result.stderr
    jobs = planned_jobs(result.stdout)
    expected = {"train": 15, "run_qtable": 75, "validate": 75, "select": 15, "qtable": 15, "evaluate": 15,
                "seed_qtable": 60, "evaluate_seed": 60, "seed_summary": 1, "render_seed_study": 1,
                "aggregate": 1, "render_main_table": 1, "render_hyperparams": 1, "render_trajectories": 1,
                "render_training_curves": 3, "all": 1}  # fmt: skip
    assert {rule: sum(1 for name, _ in jobs if name == rule) for rule in expected} == expected
    assert not (tmp_path / "results").exists()


def test_a_checkpointed_bundle_is_resumed_first_and_the_others_go_longest_first(tmp_path):
    """A bundle whose first run's directory holds the trainer's checkpoint has the highest priority of
    the training jobs, so an interrupted search finishes the bundles it had started first; the others
    go by their estimated CPU time (the larger grids' and the dearer agents' and time steps first).
    The jobs that follow training go before any of them, as soon as their inputs exist."""
    from qspirl.pipeline.plan import FOLLOW_UP_PRIORITY, RESUME_PRIORITY
    from qspirl.training.trainer import CHECKPOINT_NAME

    root = copy_workflow(tmp_path)
    run = root / "results/runs/30/qsnn/fmax100-T20-dt0.05-tm0.02-ts0.005/seed1"  # the 30×30 QSNN's bundle
    run.mkdir(parents=True)
    (run / CHECKPOINT_NAME).write_bytes(b"")
    result = snakemake(root, "-n")
    assert result.returncode == 0, result.stderr
    priorities, rule = {}, None
    for line in result.stdout.splitlines():
        if match := re.match(r"^\s*(?:local)?rule (\w+):$", line):
            rule = match.group(1)
        elif match := re.match(r"^\s+priority: (\d+)$", line):
            priorities[rule] = int(match.group(1))
    follow_ups = {rule: priorities.pop(rule) for rule in list(priorities) if not rule.startswith("train_")}
    assert set(follow_ups) >= {"run_qtable", "validate", "select", "qtable", "evaluate", "noisy_eval"}
    assert set(follow_ups.values()) == {FOLLOW_UP_PRIORITY} and FOLLOW_UP_PRIORITY > RESUME_PRIORITY
    assert priorities.pop("train_30_qsnn_000") == RESUME_PRIORITY
    assert len(priorities) == 14 and max(priorities.values()) < RESUME_PRIORITY
    order = sorted(priorities, key=priorities.get, reverse=True)
    assert order[:2] == ["train_40_snn_000", "train_40_qsnn_000"]  # T = 20 makes the 40×40 SNN the dearest
    assert order.index("train_20_qsnn_000") < 5  # the hardware run waits for it: not left to the end
    assert set(order[-3:]) == {f"train_{env}_qtable_000" for env in (20, 30, 40)}


def test_selection_on_the_test_split_plays_every_candidate_run_on_the_test_seeds(tmp_path):
    """``selection.split: test``: rule select reads each candidate run's test episodes (rule run_test),
    not its validation ones; nothing else of the chain changes."""
    root = copy_workflow(tmp_path)
    (root / "split.yaml").write_text(yaml.safe_dump({"selection": {"split": "test"}}))
    result = snakemake(root, "-n", "--configfile", "split.yaml")
    assert result.returncode == 0, result.stderr
    counts = {rule: sum(1 for name, _ in planned_jobs(result.stdout) if name == rule)
              for rule in ("run_test", "validate", "select", "evaluate")}  # fmt: skip
    assert counts == {"run_test": 75, "validate": 0, "select": 15, "evaluate": 15}  # every run of five seeds


def hardware_dry_run(tmp_path: Path, overlay: dict) -> tuple[subprocess.CompletedProcess, dict[str, str]]:
    """A dry run of the default config with ``overlay``, and each planned hardware job's input files."""
    root = copy_workflow(tmp_path)
    (root / "hardware.yaml").write_text(yaml.safe_dump(overlay))
    result = snakemake(root, "-n", "--configfile", "hardware.yaml")
    inputs, rule = {}, None
    for line in result.stdout.splitlines():
        if match := re.match(r"^(?:local)?rule (\w+):$", line):
            rule = match.group(1)
        elif rule in ("hardware", "noisy_eval", "render_circuit") and (match := re.match(r"^\s+input: (.*)$", line)):
            inputs[rule] = match.group(1)
    return result, inputs


def test_the_hardware_run_plays_the_configured_env(tmp_path):
    """``hardware.env: 30`` with ``envs: [30]``: the hardware jobs take the 30×30 QSNN's selection."""
    result, inputs = hardware_dry_run(tmp_path, {"envs": [30], "hardware": {"env": 30}})
    assert result.returncode == 0, result.stderr
    assert set(inputs) == {"hardware", "noisy_eval", "render_circuit"}
    for files in inputs.values():
        assert "results/selected/30/qsnn.json" in files and "/20/" not in files
    assert "results/qtables/30/qsnn.npz" in inputs["hardware"]


def test_a_hardware_env_that_is_not_trained_skips_the_hardware_outputs(tmp_path):
    result, inputs = hardware_dry_run(tmp_path, {"envs": [30]})
    assert result.returncode == 0, result.stderr
    assert inputs == {}
    assert "trains no qsnn at env 20; the hardware outputs are skipped" in result.stdout + result.stderr


def test_conda_environment_pins_the_lock():
    environment = yaml.safe_load((ROOT / "workflow" / "envs" / "qspirl.yaml").read_text())
    pip = next(item["pip"] for item in environment["dependencies"] if isinstance(item, dict))
    pins = [line for line in pip if "==" in line]
    lock = [line.strip() for line in (ROOT / "environment.lock").read_text().splitlines() if "==" in line]
    assert pins == lock


# ----------------------------------------------------------------------------------------------
# The smoke pipeline end to end (minutes)
# ----------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def smoke(smoke_run: SmokeRun) -> Path:
    """The session's smoke run (``--configfile config/smoke.yaml``; through Slurm when its tests are on)."""
    return smoke_run.root


def selections(root: Path) -> dict[str, dict]:
    return {agent: read_json(root / f"results/selected/{ENV}/{agent}.json") for agent in AGENTS}


def candidate_runs(root: Path, agent: str) -> list[Path]:
    return sorted((root / f"results/runs/{ENV}/{agent}").glob("*/seed*"))


@pytest.mark.workflow
def test_a_twin_run_is_its_sources_training_table_and_validation_under_its_own_hyperparameters(smoke):
    runs = smoke / f"results/runs/{ENV}/snn"
    twin, source = runs / "fmax200-T5-dt0.1-tm0.02-ts0.01/seed1", runs / "fmax100-T5-dt0.2-tm0.02-ts0.01/seed1"
    models = [torch.load(run / "model.pt", weights_only=False) for run in (twin, source)]
    assert all(torch.equal(value, models[1]["state_dict"][name]) for name, value in models[0]["state_dict"].items())
    assert (models[0]["hparams"]["f_max"], models[0]["hparams"]["dt"]) == (200.0, 0.1)
    assert read_json(twin / "meta.json")["twin_of"] == f"results/runs/{ENV}/snn/fmax100-T5-dt0.2-tm0.02-ts0.01/seed1"
    table, meta = load_qtable(twin / "qtable.npz")  # copied by the twins job, as its validation is
    assert (table == load_qtable(source / "qtable.npz")[0]).all() and meta["twin_of"] == str(source.relative_to(smoke))
    assert parquet_meta(twin / "val_episodes.parquet")["twin_of"] == meta["twin_of"]
    assert (smoke / f"results/logs/twins/{ENV}/snn.log").exists()

    def job_log(rule: str, run: Path) -> Path:
        return smoke / f"results/logs/{rule}/{ENV}/snn/{run.parent.name}/seed1.log"

    assert job_log("run_qtable", source).exists() and job_log("validate", source).exists()
    assert not job_log("run_qtable", twin).exists() and not job_log("validate", twin).exists()  # no jobs of its own


@pytest.mark.workflow
def test_every_run_has_its_artefacts(smoke):
    assert {agent: len(candidate_runs(smoke, agent)) for agent in AGENTS} == {
        "qtable": 1, "mlp": 2, "snn": 3, "qmlp": 1, "qsnn": 1,
    }  # fmt: skip
    for run in (run for agent in AGENTS for run in candidate_runs(smoke, agent)):
        assert (run / "model.pt").stat().st_size > 0 and not (run / "checkpoint.pt").exists()
        log = read_parquet(run / "train_log.parquet")
        assert list(log.columns) == list(LOG_COLUMNS) and len(log) == SMOKE["train"]["episodes"]
        meta = read_json(run / "meta.json")
        assert {"config", "seed", "versions", "torch", "git_commit"} <= set(meta)
        assert meta["torch"]["version"] == torch.__version__ and meta["torch"]["cuda"] == torch.version.cuda
        table, meta = load_qtable(run / "qtable.npz")
        assert table.shape == (2560, 5) and meta["encoding_seed"] == 0 and meta["encoding_draws"] == 1
        episodes = read_parquet(run / "val_episodes.parquet")
        assert list(episodes.columns) == list(EPISODE_COLUMNS) and list(episodes["seed"]) == VALIDATION * 2
        assert episodes["protocol"].tolist() == ["unmasked"] * len(VALIDATION) + ["masked"] * len(VALIDATION)
    for bundle in Plan.of(load_config(ROOT / "config" / "config.yaml", ROOT / "config" / "smoke.yaml")).bundles():
        where = f"{bundle.env}/{bundle.agent}/bundle{bundle.index:03d}"
        assert (smoke / "results/logs/train" / f"{where}.log").exists()
        assert (smoke / "results/benchmarks/train" / f"{where}.tsv").exists()


@pytest.mark.workflow
def test_selection_follows_the_rule(smoke):
    threshold = SMOKE["selection"]["threshold"]
    for agent, record in selections(smoke).items():
        scores = {}
        for run in candidate_runs(smoke, agent):
            episodes = of_protocol(read_parquet(run / "val_episodes.parquet"), "unmasked")
            success = episodes["success"].to_numpy(bool)
            lengths = episodes["path_length"].to_numpy(float)[success]
            spl = np.where(success, episodes["shortest_path_length"] / np.maximum(episodes["path_length"],
                           episodes["shortest_path_length"]), 0.0).mean()  # fmt: skip
            scores[f"{run.parent.name}/{run.name}"] = (
                success.mean(),
                lengths.mean() if success.any() else math.inf,
                spl,
            )
        passing = {cid: s for cid, s in scores.items() if s[0] >= threshold}
        if passing:
            expected = min(passing, key=lambda cid: (passing[cid][1], -passing[cid][2], cid))
        else:
            expected = min(scores, key=lambda cid: (-scores[cid][0], scores[cid][1], -scores[cid][2], cid))
        assert record["winner"] == expected, agent
        assert record["met_threshold"] == bool(passing) and record["below_threshold"] == (not passing)
        assert set(record["candidates"]) == set(scores)
        assert record["winner"] == f"{record['config']}/seed{record['seed']}"
        assert record["protocol"] == "unmasked" and record["split"] == "validation"


@pytest.mark.workflow
def test_the_ranking_puts_each_selection_first_and_marks_the_papers_configuration(smoke):
    ranking = read_parquet(smoke / "results/tables/ranking.parquet")
    for agent, record in selections(smoke).items():
        rows = ranking[ranking["agent"] == agent]
        assert rows["config"].iloc[0] == record["config"] and rows["selected"].sum() == 1 and rows["selected"].iloc[0]
        assert sorted(rows["config"]) == sorted(record["configs"]) and list(rows["rank"]) == [*range(1, len(rows) + 1)]
        assert rows["sr"].tolist() == [record["configs"][cid]["sr"] for cid in rows["config"]]
    snn = ranking[ranking["agent"] == "snn"]
    assert snn.loc[snn["paper_choice"], "config"].tolist() == ["fmax100-T10-dt0.2-tm0.02-ts0.01"]
    assert set(snn["num_steps"]) == {5, 10}


@pytest.mark.workflow
def test_selected_tables_and_test_episodes(smoke):
    for agent, record in selections(smoke).items():
        table, meta = load_qtable(smoke / f"results/qtables/{ENV}/{agent}.npz")
        source, _ = load_qtable(
            smoke / f"results/runs/{ENV}/{agent}/{record['config']}/seed{record['seed']}/qtable.npz"
        )
        assert np.array_equal(table, source)
        assert meta["encoding_seed"] == 0 and meta["selection"]["config"] == record["config"]
        assert {"versions", "torch", "git_commit"} <= set(meta)
        episodes = read_parquet(smoke / f"results/eval/{ENV}/{agent}.parquet")
        assert parquet_meta(smoke / f"results/eval/{ENV}/{agent}.parquet")["torch"] == meta["torch"]
        assert list(episodes.columns) == list(EPISODE_COLUMNS) and list(episodes["seed"]) == TEST * 2


@pytest.mark.workflow
def test_main_results_table(smoke):
    table = read_parquet(smoke / "results/tables/main_results.parquet")
    assert list(table.columns) == list(MAIN_COLUMNS)
    assert list(table["agent"]) == AGENTS and set(table["env"]) == {ENV}
    chosen = selections(smoke)
    for _, row in table.iterrows():
        episodes = read_parquet(smoke / f"results/eval/{ENV}/{row['agent']}.parquet")
        expected, masked = (summarize(of_protocol(episodes, name)) for name in ("unmasked", "masked"))
        for key in MAIN_COLUMNS[2:12]:
            assert row[key] == pytest.approx(expected[key], nan_ok=True)
        assert row["protocol"] == "unmasked" and row["sr_masked"] == pytest.approx(masked["sr"])
        assert row["spl_unmasked"] == pytest.approx(expected["spl"])
        assert row["config"] == chosen[row["agent"]]["config"]
        assert row["below_threshold"] == chosen[row["agent"]]["below_threshold"]


def assert_latex_fragment(tex: str) -> None:
    """Balanced braces, matching environments, booktabs rules in order."""
    unescaped = tex.replace(r"\{", "").replace(r"\}", "")
    depth = 0
    for char in unescaped:
        depth += {"{": 1, "}": -1}.get(char, 0)
        assert depth >= 0
    assert depth == 0
    assert re.findall(r"\\begin\{(\w+)\}", tex) == re.findall(r"\\end\{(\w+)\}", tex)[::-1] == ["tabular"]
    assert tex.index(r"\toprule") < tex.index(r"\midrule") < tex.index(r"\bottomrule")


@pytest.mark.workflow
def test_latex_tables_carry_the_numbers(smoke):
    main = (smoke / "results/paper/main_results.tex").read_text()
    assert_latex_fragment(main)
    table = read_parquet(smoke / "results/tables/main_results.parquet")
    for _, row in table.iterrows():
        other = "masked" if row["protocol"] == "unmasked" else "unmasked"
        cells = [format_mean_se(row[k], row[f"{k}_se"], d, 4) for k, d in (("sr", 3), ("spl", 4), ("pl", 4), ("tr", 4))]
        cells += [format_mean_se(row[f"{k}_{other}"], row[f"{k}_{other}_se"], d, 4) for k, d in (("sr", 3), ("spl", 4))]
        line = next(line for line in main.splitlines() if re.match(rf"& {re.escape(label(row['agent']))}[$&\s]", line))
        assert [
            cell.replace(r"\textbf{", "").rstrip("}") for cell in re.sub(r"\s*\\\\\s*$", "", line).split(" & ")[1:]
        ] == cells
        assert ("dagger" in line) == bool(row["below_threshold"])
    hyper = (smoke / "results/paper/hyperparams.tex").read_text()
    assert_latex_fragment(hyper)
    for agent, record in selections(smoke).items():
        for value in record["hparams"].values():
            assert format_hparam(value) in hyper, (agent, value)


def label(agent: str) -> str:
    return {"qtable": "Q-Table", "mlp": "MLP", "snn": "SNN", "qmlp": "QMLP", "qsnn": "QSNN"}[agent]


@pytest.mark.workflow
def test_latex_tables_compile(smoke, tmp_path):
    if shutil.which("pdflatex") is None:
        pytest.skip("pdflatex is not installed; the fragments were checked to parse instead")
    document = "\n".join([
        r"\documentclass{article}", r"\usepackage{booktabs,multirow,amsmath}", r"\begin{document}",
        *(f"\\begin{{table}}\\centering\\input{{{smoke / 'results/paper' / name}}}\\end{{table}}"
          for name in ("main_results.tex", "hyperparams.tex", "ranking.tex")),
        r"\end{document}",
    ])  # fmt: skip
    (tmp_path / "tables.tex").write_text(document)
    result = subprocess.run(["pdflatex", "-halt-on-error", "-interaction=nonstopmode", "tables.tex"],
                            cwd=tmp_path, capture_output=True, text=True, timeout=120)  # fmt: skip
    assert result.returncode == 0, result.stdout[-3000:]


def assert_figure(paper: Path, stem: str) -> None:
    """``stem``.pdf is a PDF and ``stem``.png a PNG whose pixels vary (not an empty canvas)."""
    assert (paper / f"{stem}.pdf").read_bytes().startswith(b"%PDF"), stem
    assert (paper / f"{stem}.png").read_bytes().startswith(b"\x89PNG"), stem
    assert float(np.asarray(matplotlib.image.imread(paper / f"{stem}.png")).std()) > 0, stem


@pytest.mark.workflow
def test_figures_are_written(smoke):
    paper = smoke / "results/paper"
    for stem in ("trajectories", f"training_curves_{ENV}", f"circuit_{BACKEND}", f"noisy_eval_{BACKEND}"):
        assert_figure(paper, stem)
    assert not (paper / "seed_study.png").exists()  # one training seed: no seed study


@pytest.mark.workflow
def test_fixed_hyperparameters_are_the_smoke_configs(smoke):
    tex = (smoke / "results/paper/fixed_hyperparams.tex").read_text()
    assert_latex_fragment(tex)
    train = SMOKE["train"]
    assert f"& Episodes & {train['episodes']}$^{{\\ast}}$ \\\\" in tex
    assert f"& Batch size & {train['batch_size']}$^{{\\ast}}$ \\\\" in tex
    assert "& Qubits $q$ & 8 \\\\" in tex and "& Hidden neurons (Quantum) & 35 \\\\" in tex
    assert "Episodes 800" in tex.splitlines()[-1]  # the note gives the paper's value


@pytest.mark.workflow
def test_the_circuit_figure_has_the_hardware_runs_transpiled_numbers(smoke):
    """The circuit drawn is the one the hardware rule transpiled: the same depth and two-qubit gates."""
    circuit = read_json(smoke / f"results/hardware/{BACKEND}/circuit.json")
    hardware = read_json(smoke / f"results/hardware/{BACKEND}/metrics.json")
    for key in ("transpiled_depth", "two_qubit_gates", "count_ops", "layout"):
        assert circuit[key] == hardware[key], key
    caption = (smoke / f"results/hardware/{BACKEND}/circuit_caption.rst").read_text()
    assert f"depth {circuit['transpiled_depth']}, {circuit['two_qubit_gates']} two-qubit gates" in caption


@pytest.mark.workflow
def test_a_second_run_has_nothing_to_do(smoke):
    result = snakemake(smoke, "-n", "--configfile", "config/smoke.yaml")
    assert result.returncode == 0, result.stderr
    assert "Nothing to be done" in result.stdout + result.stderr


@pytest.mark.workflow
def test_changing_one_agent_reruns_only_its_chain(smoke):
    changed = json.loads(json.dumps(SMOKE))
    changed["candidates"]["mlp"] = [{"activation": ["relu", "sigmoid"]}]
    (smoke / "changed.yaml").write_text(yaml.safe_dump(changed, sort_keys=False))  # key order is part of params
    result = snakemake(smoke, "-n", "--configfile", "changed.yaml")
    assert result.returncode == 0, result.stderr
    jobs = planned_jobs(result.stdout)
    per_agent = [(rule, wildcards) for rule, wildcards in jobs if "agent" in wildcards]
    assert {wildcards["agent"] for _, wildcards in per_agent} == {"mlp"}
    # The MLP's candidates share one bundle (they differ in the activation only), whose runs changed: it reruns.
    trained = re.findall(r"results/runs/20/mlp/([^/]+)/seed1/model\.pt", result.stdout)
    assert set(trained) == {"act-relu", "act-sigmoid"}
    # The ledger's selection switches read the MLP's default run, which retrains with its bundle.
    assert {rule for rule, wildcards in jobs if "agent" not in wildcards} <= SHARED_RULES | {"ledger"}


def edited_library(root: Path, module: str) -> dict[str, str]:
    """The environment of a run whose library is a copy with one statement added to a function body of ``module``
    (a path under the package, e.g. ``evaluation/metrics``)."""
    package = Path(next(iter(importlib.util.find_spec("qspirl").submodule_search_locations)))
    copy = root / "src" / "qspirl"
    shutil.copytree(package, copy, ignore=shutil.ignore_patterns("__pycache__"))
    path = copy / f"{module}.py"
    lines = path.read_text().splitlines(keepends=True)
    function = next(
        node
        for node in ast.parse("".join(lines)).body
        if isinstance(node, ast.FunctionDef) and len(node.body) > 1 and node.body[1].lineno > node.lineno
    )
    first = function.body[1] if isinstance(function.body[0], ast.Expr) else function.body[0]  # after a docstring
    lines.insert(first.lineno - 1, " " * first.col_offset + "edited = None\n")
    path.write_text("".join(lines))
    return {**os.environ, "PYTHONPATH": str(copy.parent)}


@pytest.mark.workflow
@pytest.mark.parametrize(
    ("module", "rerun", "kept"),
    [("evaluation/metrics", {"validate", "select", "qtable", "evaluate", "aggregate", "numbers"},
      {"train", "run_qtable"}),
     ("training/trainer", {"train"}, set()),
     ("evaluation/stats", {"seed_summary", "compare_agents", "numbers"},
      {"train", "qtable", "evaluate", "hardware", "noisy_eval"})],
)  # fmt: skip
def test_a_library_change_reruns_the_jobs_that_execute_it(smoke, tmp_path, module, rerun, kept):
    result = snakemake(smoke, "-n", "--configfile", "config/smoke.yaml", env=edited_library(tmp_path, module))
    assert result.returncode == 0, result.stderr
    planned = {rule for rule, _ in planned_jobs(result.stdout)}
    assert rerun <= planned and not kept & planned, planned


@pytest.mark.workflow
@pytest.mark.parametrize(
    ("backend", "message"),
    [("ibm_fez", "'ibm_fez', an IBM Quantum backend, but QISKIT_IBM_TOKEN is not set: export QISKIT_IBM_TOKEN"),
     ("fake_nowhere", "hardware.backend='fake_nowhere' is not a fake device of qiskit-ibm-runtime's fake provider")],
)  # fmt: skip
def test_a_refused_backend_stops_the_plan_and_keeps_every_result(smoke, tmp_path, backend, message):
    kept = sorted((smoke / "results/hardware").rglob("*")) + sorted((smoke / "results/paper").glob("*"))
    before = {path: path.stat().st_mtime_ns for path in kept}
    (tmp_path / "backend.yaml").write_text(yaml.safe_dump({"hardware": {"backend": backend}}))
    env = {key: value for key, value in os.environ.items() if not key.startswith("QISKIT_IBM_")}
    for target in ("hardware_all", "all"):
        args = (target, "--cores", "2", "--configfile", "config/smoke.yaml", str(tmp_path / "backend.yaml"))
        result = snakemake(smoke, *args, env=env)
        assert result.returncode != 0 and message in result.stdout + result.stderr
    assert {path: path.stat().st_mtime_ns for path in kept} == before


@pytest.mark.workflow
def test_another_backend_runs_beside_the_first(smoke, tmp_path):
    (tmp_path / "aer.yaml").write_text(yaml.safe_dump({"hardware": {"backend": "aer"}}))
    result = snakemake(smoke, "-n", "--configfile", "config/smoke.yaml", str(tmp_path / "aer.yaml"))
    assert result.returncode == 0, result.stderr
    jobs = planned_jobs(result.stdout)
    assert {wildcards["backend"] for rule, wildcards in jobs if rule in {"hardware", "noisy_eval"}} == {"aer"}
    expected = {"hardware", "noisy_eval", "render_circuit", "render_noisy_eval", "numbers", "report_source",
                "report_pdf", "all"}  # fmt: skip
    assert {rule for rule, _ in jobs} == expected - ({"report_pdf"} if TEX_ENGINE is None else set())
    assert "results/hardware/aer/episode.parquet" in result.stdout


@pytest.mark.workflow
def test_report_builds(smoke):
    result = snakemake(smoke, "--configfile", "config/smoke.yaml", "--report", "results/report.html")
    assert result.returncode == 0, result.stderr
    html = (smoke / "results/report.html").read_text()
    assert "success-weighted path length" in html and "Test trajectories of the qsnn agent" in html
    depth = read_json(smoke / f"results/hardware/{BACKEND}/circuit.json")["transpiled_depth"]
    assert f"depth {depth}" in html  # the circuit's caption, written by its job
    for caption in ("Fixed hyperparameters", "The noisy evaluation as a figure", "exploration temperature"):
        assert caption in html, caption


@pytest.mark.workflow
def test_noisy_eval_covers_every_test_seed(smoke):
    """The noisy Q-table: exact, shot noise and device noise on every test seed; exact = main table; the
    smoke config's sample of states ran, the other rows are the exact table's."""
    summary = read_parquet(smoke / f"results/tables/noisy_eval_{BACKEND}.parquet")
    shots = SMOKE["hardware"]["shots"]
    assert list(summary["condition"]) == ["exact", "shot_noise", "device_noise"]
    sampled = SMOKE["hardware"]["noisy_eval_states"]
    assert list(summary["shots"]) == [0, shots, shots] and list(summary["n_states"]) == [2560, sampled, sampled]
    assert set(summary["n_episodes"]) == {len(TEST)}
    main = read_parquet(smoke / "results/tables/main_results.parquet").set_index("agent").loc["qsnn"]
    for key in ("sr", "sr_se", "spl", "spl_se", "pl", "pl_se", "tr", "tr_se"):
        assert summary.loc[0, key] == pytest.approx(main[key], nan_ok=True)
    table, _ = load_qtable(smoke / f"results/qtables/{ENV}/qsnn.npz")
    with np.load(smoke / f"results/hardware/{BACKEND}/noisy_qtables.npz") as data:
        assert np.array_equal(data["q_exact"], table) and data["q_device_noise"].shape == table.shape
        states = data["states_device_noise"]
        assert states.size == sampled and np.array_equal(data["states_shot_noise"], states)
        others = np.setdiff1d(np.arange(2560), states)  # the rows whose circuit did not run stay exact
        assert np.array_equal(data["q_device_noise"][others], table[others])
        assert not np.array_equal(data["q_device_noise"][states], table[states])
    for condition in summary["condition"]:
        episodes = read_parquet(smoke / f"results/hardware/{BACKEND}/noisy_eval_{condition}.parquet")
        assert list(episodes.columns) == list(EPISODE_COLUMNS) and list(episodes["seed"]) == TEST * 2
    assert_latex_fragment((smoke / f"results/paper/noisy_eval_{BACKEND}.tex").read_text())


# ----------------------------------------------------------------------------------------------
# Beside the paper, and the report
# ----------------------------------------------------------------------------------------------


@pytest.mark.workflow
def test_versus_paper_has_every_number_of_the_smoke_env(smoke):
    table = read_parquet(smoke / "results/tables/vs_paper.parquet")
    assert list(table.columns) == list(VERSUS_COLUMNS) and len(table) == len(AGENTS) * 4 == 20
    main = read_parquet(smoke / "results/tables/main_results.parquet").set_index("agent")
    paper = load_paper_results().set_index(["env", "agent"])
    for _, row in table.iterrows():
        assert row["env"] == ENV and row["ours"] == pytest.approx(main.at[row["agent"], row["metric"]], nan_ok=True)
        assert row["paper"] == paper.at[(ENV, row["agent"]), row["metric"]]
        assert row["verdict"] in {"agrees", "differs", "undetermined"}
    assert_latex_fragment((smoke / "results/paper/vs_paper.tex").read_text())


@pytest.mark.workflow
def test_paper_claims_are_checked_where_one_env_allows(smoke):
    claims = read_parquet(smoke / "results/tables/paper_claims.parquet")
    assert list(claims.columns) == list(CLAIM_COLUMNS) and list(claims["claim"]) == ["a", "b", "c", "d"]
    assert claims.set_index("claim")["holds"].isna().to_dict() == {"a": False, "b": True, "c": False, "d": False}
    assert (claims["basis"] == REPORTED_RUN).all()  # one training seed
    assert_latex_fragment((smoke / "results/paper/paper_claims.tex").read_text())


@pytest.mark.workflow
def test_one_seed_statistics(smoke):
    summary = read_parquet(smoke / "results/tables/seed_summary.parquet")
    main = read_parquet(smoke / "results/tables/main_results.parquet")
    assert (summary["n_seeds"] == 1).all() and summary["sr_low"].isna().all()
    assert list(main["sr_seed_mean"]) == list(main["sr"]) and (main["n_seeds"] == 1).all()
    comparison = read_parquet(smoke / "results/tables/agent_comparison.parquet")
    assert list(comparison.columns) == list(COMPARISON_COLUMNS) and len(comparison) == 2 * len(DEFAULT_PAIRS)
    assert (comparison["n_pairs"] == len(TEST)).all() and comparison["seed_low"].isna().all()
    for name in ("seed_summary", "agent_comparison"):
        assert_latex_fragment((smoke / f"results/paper/{name}.tex").read_text())


@pytest.mark.workflow
def test_the_ledger_flips_every_switch_once(smoke):
    """The smoke config flips each of the ledger's switches once; every variant has its row, against
    the default runs' test episodes, and the LaTeX parses."""
    ledger = read_parquet(smoke / "results/tables/ledger.parquet")
    assert list(ledger.columns) == list(LEDGER_COLUMNS)
    variants = SMOKE["ablation"]["variants"]
    expected = {(v["switch"], agent) for v in variants for agent in v.get("agents", AGENTS)}
    assert {(row.switch, row.agent) for row in ledger.itertuples() if row.switch != "(default)"} == expected
    assert set(ledger.loc[ledger["switch"] == "(default)", "agent"]) == set(AGENTS)
    trained = [v for v in variants if v["switch"].split(".")[0] in ("env", "train", "hparams")]
    for variant in trained:
        name = f"{variant['switch']}-{str(variant['value']).lower()}"
        assert list((smoke / "results/ablation" / name).glob("*/*/*/seed1/model.pt")), name
    converted = list((smoke / "results/ablation/qtable.encoding_draws-10").glob("*/*/*/seed1/qtable.npz"))
    assert converted and all(load_qtable(path)[1]["encoding_draws"] == 10 for path in converted)
    assert not list((smoke / "results/ablation/qtable.encoding_draws-10").glob("*/*/*/seed1/model.pt"))
    for name in ("evaluate.mask_invalid-true", "selection.unit-run", "selection.split-test"):
        assert not (smoke / "results/ablation" / name).exists(), name  # read from the default runs' files
    assert ledger[["sr_mean", "spl_mean"]].notna().all().all()
    assert_latex_fragment((smoke / "results/paper/ledger.tex").read_text())


@pytest.mark.workflow
def test_the_results_page_is_written_from_the_runs_tables(smoke, tmp_path):
    page = write_results_page(smoke / "results", tmp_path / "docs" / "results.md").read_text()
    main = read_parquet(smoke / "results/tables/main_results.parquet")
    lines = page.splitlines()
    for row in main.to_dict("records"):
        cells = [f"{row['sr']:.2f} ± {row['sr_se']:.3f}", f"{row['spl']:.3f} ± {row['spl_se']:.3f}",
                 f"{row['sr_masked']:.2f} ± {row['sr_masked_se']:.3f}"]  # fmt: skip
        label = AGENT_LABELS[row["agent"]] + ("†" if row["below_threshold"] else "")
        line = next(line for line in lines if line.startswith(f"| {row['env']} | {label} | `{row['config']}` |"))
        assert all(f" {cell} |" in line for cell in cells), (line, cells)
    versus = read_parquet(smoke / "results/tables/vs_paper.parquet")
    assert f"all five actions), {(versus['verdict'] == 'agrees').sum()} of {len(versus)} (SR " in page
    ledger = read_parquet(smoke / "results/tables/ledger.parquet")
    for row in ledger.to_dict("records"):
        value = f"`{row['value']}`" if row["value"] else "–"
        assert any(line.startswith(f"| `{row['switch']}` | {value} | {row['env']} |") for line in lines), row
    ranking = read_parquet(smoke / "results/tables/ranking.parquet")
    searched = ranking.groupby("agent")["config"].count()
    assert "## The search" in page and sorted(searched[searched > 1].index) == ["mlp", "snn"]
    assert any(line.startswith(f"| {ENV} | SNN | 3 | ") for line in lines)  # a twin among the three
    depth = read_json(smoke / f"results/hardware/{BACKEND}/metrics.json")["transpiled_depth"]
    assert f"| {depth} |" in page
    figures = sorted(path.name for path in (tmp_path / "docs" / "figures").iterdir())
    assert "training_curves_20.png" in figures and all(f"(figures/{name})" in page for name in figures)
    # a second page of the same run links the first page's figures instead of copying them again
    second = write_results_page(smoke / "results", tmp_path / "docs" / "other.md", figure_dir="figures/other")
    assert not (tmp_path / "docs/figures/other").exists()
    assert all(f"(figures/{name})" in second.read_text() for name in figures)


@pytest.mark.workflow
def test_the_report_source_its_numbers_and_its_pdf(smoke):
    paper = smoke / "results/paper"
    assert (paper / "report.tex").read_text() == (ROOT / "workflow/report/reproduction.tex").read_text()
    noisy = ["noisy"] if (paper / f"noisy_eval_{BACKEND}.tex").exists() else []
    ledger = ["ledger"] if SMOKE["ablation"]["variants"] else []
    sections = ["hyperparams", "search", "hardware", "circuit", *noisy, *ledger]
    generated = (paper / "report_sections.tex").read_text().splitlines()
    assert generated[1:-1] == [f"\\qs{name}true" for name in sections]
    assert all(f"\\curveFigure{{{env}}}" in generated[-1] for env in SMOKE["envs"])
    numbers = (paper / "numbers.tex").read_text()
    qsnn = read_parquet(smoke / "results/tables/main_results.parquet").set_index("agent").loc["qsnn"]
    assert f"\\newcommand{{\\qsnnSRtwenty}}{{{qsnn['sr']:.3f}}}" in numbers
    assert "\\newcommand{\\nTrainSeeds}{1}" in numbers and "\\hwSPL" in numbers and "\\circuitDepth" in numbers
    status = read_json(paper / "report_status.json")
    assert status["sections"] == sections
    if TEX_ENGINE is None:
        assert status["engine"] is None and status["pdf"] is None and not (paper / "report.pdf").exists()
    else:
        assert status["engine"] == Path(TEX_ENGINE).name and status["pdf"] == "results/paper/report.pdf"
        assert (paper / "report.pdf").read_bytes().startswith(b"%PDF")
        assert sorted(path.name for path in paper.glob("report.*")) == ["report.pdf", "report.tex"]


# ----------------------------------------------------------------------------------------------
# Two training seeds: selection over pooled seeds, every seed of the winner evaluated
# ----------------------------------------------------------------------------------------------

#: The second-seed run: a copy of the smoke run, MLP (two candidates) and QMLP only, no hardware,
#: so that it stays short and the report is built without its hardware section.
TWO_SEEDS = {"seeds": {"train": [1, 2]}, "agents": ["mlp", "qmlp"], "figures": {"trajectory_agent": "qmlp"},
             "hardware": {"backend": "none"}}  # fmt: skip


@pytest.fixture(scope="module")
def two_seeds(smoke, tmp_path_factory) -> Path:
    """A copy of the smoke run, then MLP and QMLP with a second training seed of every candidate."""
    root = tmp_path_factory.mktemp("seeds") / "workflow"
    shutil.copytree(smoke, root, symlinks=True)
    (root / "seeds.yaml").write_text(yaml.safe_dump(TWO_SEEDS))
    result = snakemake(root, "--cores", "2", "--configfile", "config/smoke.yaml", "seeds.yaml", timeout=1800)
    assert result.returncode == 0, result.stdout[-5000:] + result.stderr[-5000:]
    return root


@pytest.mark.workflow
def test_two_seeds_select_a_config_and_evaluate_both_of_its_seeds(two_seeds):
    for agent in TWO_SEEDS["agents"]:
        record = read_json(two_seeds / f"results/selected/{ENV}/{agent}.json")
        assert record["seeds"] == [1, 2] and record["winner"] == f"{record['config']}/seed1"
        assert len(record["candidates"]) == 2 * len(record["configs"]) == len(candidate_runs(two_seeds, agent))
        pooled = pd.concat([of_protocol(read_parquet(two_seeds / f"results/runs/{ENV}/{agent}/{record['config']}"
                                                     f"/seed{seed}/val_episodes.parquet"), "unmasked")
                            for seed in (1, 2)])  # fmt: skip
        assert record["configs"][record["config"]]["sr"] == pytest.approx(pooled["success"].mean())
        assert list(read_parquet(two_seeds / f"results/eval/{ENV}/{agent}/seed2.parquet")["seed"]) == TEST * 2
        _, meta = load_qtable(two_seeds / f"results/qtables/{ENV}/{agent}/seed2.npz")
        assert meta["selection"]["seed"] == 2 and meta["source"].endswith(f"{record['config']}/seed2/qtable.npz")
    assert not list((two_seeds / "results/eval").glob("*/*/seed1.parquet"))


@pytest.mark.workflow
def test_two_seeds_summary_comparison_and_report(two_seeds):
    agents = TWO_SEEDS["agents"]
    per_seed = read_parquet(two_seeds / "results/tables/seed_metrics.parquet")
    assert list(per_seed.columns) == list(SEED_METRICS_COLUMNS) and len(per_seed) == 2 * len(agents) * len(PROTOCOLS)
    summary = read_parquet(two_seeds / "results/tables/seed_summary.parquet").set_index(["agent", "protocol"])
    main = read_parquet(two_seeds / "results/tables/main_results.parquet").set_index("agent")
    for agent, protocol in itertools.product(agents, PROTOCOLS):
        paths = (f"results/eval/{ENV}/{agent}.parquet", f"results/eval/{ENV}/{agent}/seed2.parquet")
        rates = [summarize(of_protocol(read_parquet(two_seeds / path), protocol))["sr"] for path in paths]
        row = summary.loc[(agent, protocol)]
        assert row["n_seeds"] == main.at[agent, "n_seeds"] == 2 and row["sr_mean"] == pytest.approx(np.mean(rates))
        assert row["sr_low"] <= np.mean(rates) <= row["sr_high"]
        assert protocol != "unmasked" or row["sr_mean"] == main.at[agent, "sr_seed_mean"]
    assert "over 2 seeds" in (two_seeds / "results/paper/main_results.tex").read_text()
    assert_figure(two_seeds / "results/paper", "seed_study")
    comparison = read_parquet(two_seeds / "results/tables/agent_comparison.parquet")
    assert list(zip(comparison["agent_a"], comparison["agent_b"], comparison["metric"], strict=False)) == [
        ("qmlp", "mlp", "sr"), ("qmlp", "mlp", "spl"),
    ]  # fmt: skip
    assert (comparison["n_seeds"] == 2).all() and (comparison["n_pairs"] == 2 * len(TEST)).all()
    assert len(read_parquet(two_seeds / "results/tables/vs_paper.parquet")) == 4 * len(agents)
    claims = read_parquet(two_seeds / "results/tables/paper_claims.parquet")
    assert (claims["basis"] == "the means over 2 training seeds").all()
    paper = two_seeds / "results/paper"
    assert "\\newcommand{\\nTrainSeeds}{2}" in (paper / "numbers.tex").read_text()
    # No hardware (the QSNN is not configured); the MLP's two configs searched; the ledger keeps the
    # variants that name MLP or QMLP.
    assert read_json(paper / "report_status.json")["sections"] == ["hyperparams", "seeds", "search", "ledger"]
    if TEX_ENGINE is not None:
        assert (paper / "report.pdf").stat().st_mtime >= (paper / "numbers.tex").stat().st_mtime
