"""Figures on synthetic episodes, training logs and result tables: what is drawn, and that the files are written;
and the fixed-hyperparameter table from a config."""

from __future__ import annotations

import re

import numpy as np
import pandas as pd
import pytest

from qspirl.artefacts import read_parquet, write_parquet
from qspirl.env.grid import EnvConfig
from qspirl.report.figures import (
    draw_trajectory,
    pick_episode,
    save_figure,
    training_curves_figure,
    trajectories_figure,
)


def episode(seed: int, size: int, success: bool = True) -> dict:
    """A diagonal walk from (1, 1) towards the goal, two static obstacles, one or two dynamic traces."""
    steps = size - 2 if success else 3
    return {
        "seed": seed,
        "outcome": "goal" if success else "static",
        "success": success,
        "agent_path": [[1 + k, 1 + k] for k in range(steps + 1)],
        "dynamic_paths": [[[5, 2 + k // 2] for k in range(steps + 1)]] * (1 if size < 40 else 3),
        "static_obstacles": [[3, 7], [10, 2]],
    }


@pytest.fixture
def frame(tmp_path) -> pd.DataFrame:
    """Episodes round-tripped through Parquet, so cells are the nested arrays the rules read."""
    rows = [episode(2001, 20, success=False), episode(2003, 20), episode(2002, 20)]
    write_parquet(tmp_path / "episodes.parquet", pd.DataFrame(rows), {})
    return read_parquet(tmp_path / "episodes.parquet")


def test_pick_episode_takes_the_first_success_by_seed(frame):
    assert pick_episode(frame)["seed"] == 2002
    assert pick_episode(frame[~frame["success"]])["seed"] == 2001


def test_a_trajectory_draws_obstacles_traces_path_start_and_goal(frame):
    env_config = EnvConfig.for_size(20)
    figure = trajectories_figure([(env_config, pick_episode(frame))], "qsnn")
    ax = figure.axes[0]
    grid = ax.images[0].get_array()
    assert grid.shape == (20, 20) and grid.sum() == 2 and grid[7, 3] == 1 and grid[2, 10] == 1  # row y, column x
    lines = {line.get_label(): line for line in ax.get_lines()}
    assert lines["dynamic obstacle"].get_linestyle() == "--"
    assert list(lines["agent"].get_xdata()) == list(range(1, 20))
    assert tuple(lines["start"].get_xydata()[0]) == (1, 1) and tuple(lines["goal"].get_xydata()[0]) == (19, 19)
    assert "seed 2002" in ax.get_title()


def test_three_environments_side_by_side():
    panels = [(EnvConfig.for_size(size), episode(2000, size)) for size in (20, 30, 40)]
    figure = trajectories_figure(panels, "qsnn")
    assert len(figure.axes) == 3
    assert [ax.get_xlim()[1] for ax in figure.axes] == [19.5, 29.5, 39.5]
    dashed = [line for line in figure.axes[2].get_lines() if line.get_linestyle() == "--"]
    assert len(dashed) == 3  # 40x40 has three dynamic obstacles
    assert "QSNN" in figure.texts[0].get_text() or "QSNN" in figure.get_suptitle()


def test_training_curves_show_rolling_success_and_return_per_agent():
    log = pd.DataFrame({"episode": range(6), "success": [False, True, True, False, True, True],
                        "return": [-100.0, 80, 90, -100, 95, 99]})  # fmt: skip
    figure = training_curves_figure({"snn": log, "qsnn": log.assign(success=False)}, window=2, env=20)
    success_ax, return_ax = figure.axes
    snn = next(line for line in success_ax.get_lines() if line.get_label() == "SNN")
    assert np.allclose(snn.get_ydata(), [0.0, 0.5, 1.0, 0.5, 0.5, 1.0])
    assert len(success_ax.get_lines()) == 2 and len(return_ax.get_lines()) == 4  # raw and rolling return
    assert "20×20" in figure.get_suptitle()


def test_training_curves_carry_the_temperature_on_a_second_axis():
    from qspirl.report.training_figure import TEMPERATURE_LABEL, training_figure

    log = pd.DataFrame({"episode": range(4), "success": [False, True, True, True], "return": [-100.0, 80, 90, 95],
                        "temperature": [1.0, 0.6, 0.3, 0.05]})  # fmt: skip
    figure = training_figure({"qsnn": log, "mlp": log.assign(temperature=log["temperature"] * 0.5)}, 2, 30)
    success_ax, return_ax, temperature_ax = figure.axes
    assert temperature_ax.get_shared_x_axes().joined(temperature_ax, success_ax)  # twin of the success panel
    lines = {line.get_label(): line for line in temperature_ax.get_lines()}
    assert set(lines) == {"QSNN temperature", "MLP temperature"}
    assert list(lines["QSNN temperature"].get_ydata()) == [1.0, 0.6, 0.3, 0.05]
    assert lines["MLP temperature"].get_linestyle() == "--"
    assert temperature_ax.get_ylim()[0] == 0.0 and "temperature" in temperature_ax.get_ylabel()
    assert len(success_ax.get_lines()) == 2 and len(return_ax.get_lines()) == 4  # the curves as before
    assert success_ax.get_legend() is None  # one legend, the figure's, below the panels
    assert [text.get_text() for text in figure.legends[0].get_texts()] == ["QSNN", "MLP", TEMPERATURE_LABEL]


def test_training_curves_without_temperatures_draw_none():
    from qspirl.report.training_figure import training_figure

    log = pd.DataFrame({"episode": range(3), "success": [False, True, True], "return": [-100.0, 80, 90]})
    figure = training_figure({"snn": log}, 2, 20)
    assert not figure.axes[2].get_lines()
    assert [text.get_text() for text in figure.legends[0].get_texts()] == ["SNN"]


def test_saved_files_are_pdf_and_png_and_reproducible(tmp_path):
    def figure():
        return trajectories_figure([(EnvConfig.for_size(20), episode(2000, 20))], "qsnn")

    pdf, png = save_figure(figure(), tmp_path / "t.pdf", tmp_path / "t.png")
    assert pdf.read_bytes().startswith(b"%PDF") and png.read_bytes().startswith(b"\x89PNG")
    first = pdf.read_bytes(), png.read_bytes()
    save_figure(figure(), tmp_path / "t.pdf", tmp_path / "t.png")  # a rerun gives byte-equal files
    assert (pdf.read_bytes(), png.read_bytes()) == first
    assert not list(tmp_path.glob(".*.tmp"))


def test_obstacles_outside_the_grid_are_ignored():
    figure = trajectories_figure(
        [(EnvConfig.for_size(20), {**episode(2000, 20), "static_obstacles": [[25, 3]]})], "mlp"
    )
    assert figure.axes[0].images[0].get_array().sum() == 0
    draw_trajectory(figure.axes[0], EnvConfig.for_size(20), episode(2000, 20))


# ----------------------------------------------------------------------------------------------
# The seed study, the noisy evaluation, the circuit: hand-made frames, no pipeline
# ----------------------------------------------------------------------------------------------


def pixels_vary(path) -> bool:
    """The PNG at ``path`` is not blank: its pixel values vary."""
    import matplotlib.image

    return float(np.asarray(matplotlib.image.imread(path)).std()) > 0


def seed_frames(seeds=(1, 2, 3)) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Per-seed metrics of two agents at two sizes, and their seed summary (qspirl.evaluation.stats)."""
    from qspirl.evaluation.stats import seed_summary

    rows = [{"env": env, "agent": agent, "protocol": protocol, "train_seed": seed,
             "sr": 0.5 + 0.1 * k + 0.01 * seed + shift, "spl": 0.4 + 0.05 * k, "pl": 10.0, "tr": 0.3}
            for env in (30, 20) for k, agent in enumerate(("qsnn", "mlp")) for seed in seeds
            for protocol, shift in (("unmasked", 0.0), ("masked", 0.2))]  # fmt: skip
    per_seed = pd.DataFrame(rows)
    return per_seed, seed_summary(per_seed)


def test_the_seed_study_draws_every_seed_its_mean_and_interval():
    from qspirl.report.seed_figure import seed_study_figure, slots

    per_seed, summary = seed_frames()
    assert [(env, agent) for env, agent, _ in slots(summary)] == [(20, "mlp"), (20, "qsnn"), (30, "mlp"), (30, "qsnn")]
    figure = seed_study_figure(per_seed, summary)
    sr_ax, spl_ax = figure.axes
    dots = [line for line in sr_ax.get_lines() if line.get_marker() == "o"]
    assert len(dots) == 4 and all(len(line.get_ydata()) == 3 for line in dots)
    first = summary.query("env == 20 and agent == 'mlp' and protocol == 'unmasked'").iloc[0]
    assert np.allclose(sorted(dots[0].get_ydata()), [0.61, 0.62, 0.63])  # mlp at 20, seeds in order
    means, intervals = sr_ax.collections[0::2], sr_ax.collections[1::2]
    assert len(means) == len(intervals) == 4
    assert means[0].get_segments()[0][0][1] == pytest.approx(first["sr_mean"])
    (low, high) = intervals[0].get_segments()[0][:, 1]
    assert (low, high) == pytest.approx((first["sr_low"], first["sr_high"])) and low < first["sr_mean"] < high
    assert [tick.get_text() for tick in sr_ax.get_xticklabels()] == ["MLP", "QSNN", "MLP", "QSNN"]
    assert {text.get_text() for text in sr_ax.texts} == {"20×20", "30×30"}
    assert "3 seeds" in figure.get_suptitle() and "unmasked" in figure.get_suptitle() and "SPL" in spl_ax.get_ylabel()
    both = seed_study_figure(per_seed, summary, ("unmasked", "masked"))
    assert len(both.axes) == 4 and "unmasked, masked greedy policy" in both.get_suptitle()
    masked_sr = both.axes[2]  # the second row: the masked protocol
    masked_dots = [line for line in masked_sr.get_lines() if line.get_marker() == "o"]
    assert np.allclose(sorted(masked_dots[0].get_ydata()), [0.81, 0.82, 0.83])
    assert masked_sr.get_ylabel().endswith("masked greedy policy") and "unmasked" in both.axes[0].get_ylabel()
    paper = pd.DataFrame({"env": [20, 30], "agent": ["mlp", "qsnn"], "sr": [0.94, 0.97], "spl": [0.85, 0.9]})
    crosses = [line for line in seed_study_figure(per_seed, summary, paper=paper).axes[0].get_lines()
               if line.get_marker() == "x"]  # fmt: skip
    assert len(crosses) == 1 and list(crosses[0].get_xdata()) == [slots(summary)[0][2], slots(summary)[3][2]]
    assert list(crosses[0].get_ydata()) == [0.94, 0.97] and crosses[0].get_label() == "the paper"
    first_row = [line.get_ydata() for line in both.axes[0].get_lines() if line.get_marker() == "o"]
    assert all(np.array_equal(a, line.get_ydata()) for a, line in zip(first_row, dots, strict=True))


def test_one_seed_has_a_dot_and_a_mean_but_no_interval():
    from qspirl.report.seed_figure import seed_study_figure

    per_seed, summary = seed_frames(seeds=(1,))
    sr_ax, _ = seed_study_figure(per_seed, summary).axes
    assert len(sr_ax.collections) == 4  # the four means, no interval line


def test_the_seed_study_names_a_missing_column():
    from qspirl.errors import ArtefactError
    from qspirl.report.seed_figure import seed_study_figure

    per_seed, summary = seed_frames()
    with pytest.raises(ArtefactError, match=r"lacks column\(s\) \['spl_low'\]"):
        seed_study_figure(per_seed, summary.drop(columns="spl_low"))
    with pytest.raises(ArtefactError, match="seed summary has no protocol column.*rerun the seed_summary rule"):
        seed_study_figure(per_seed, summary.drop(columns="protocol"))


def noisy_summary() -> pd.DataFrame:
    """A noisy-evaluation summary as the noisy_eval rule writes it (the columns the figure reads), out of order."""
    return pd.DataFrame({
        "condition": ["device_noise", "exact", "shot_noise"], "shots": [128, 0, 128],
        "sr": [0.4, 0.8, 0.6], "sr_se": [0.2, 0.1, 0.15], "spl": [0.3, 0.7, 0.5], "spl_se": [0.05, 0.04, 0.05],
        "changed_actions": [0.25, 0.0, 0.1],
    })  # fmt: skip


def test_the_noisy_evaluation_draws_sr_spl_with_errors_and_the_changed_actions():
    from qspirl.hardware.noisy_figure import noisy_eval_figure

    figure = noisy_eval_figure({"qsnn": noisy_summary()}, "fake_fez")
    sr_ax, spl_ax, changed_ax = figure.axes
    points = [line for line in sr_ax.get_lines() if line.get_marker() == "o"]
    assert [float(line.get_ydata()[0]) for line in points] == [0.8, 0.6, 0.4]  # exact, shot noise, device noise
    caps = [line for line in sr_ax.get_lines() if line.get_marker() != "o"]
    tops = sorted(float(y) for line in caps for y in line.get_ydata())
    assert tops == pytest.approx(sorted([0.7, 0.9, 0.45, 0.75, 0.2, 0.6]))  # the ±SE caps
    assert [float(line.get_ydata()[0]) for line in spl_ax.get_lines() if line.get_marker() == "o"] == [0.7, 0.5, 0.3]
    assert [patch.get_height() for patch in changed_ax.patches] == [0.1, 0.25]  # no bar for the exact table
    assert [tick.get_text() for tick in changed_ax.get_xticklabels()] == ["QSNN"]
    labels = [text.get_text() for text in figure.legends[0].get_texts()]
    assert labels == ["Exact (Q-table)", "Shot noise (128 shots)", "Device noise (128 shots)"]
    assert "fake_fez" in figure.get_suptitle()


def test_the_noisy_evaluation_groups_several_agents_and_refuses_an_unknown_condition():
    from qspirl.errors import ArtefactError
    from qspirl.hardware.noisy_figure import noisy_eval_figure

    figure = noisy_eval_figure({"qsnn": noisy_summary(), "qmlp": noisy_summary()}, "aer")
    assert [tick.get_text() for tick in figure.axes[0].get_xticklabels()] == ["QSNN", "QMLP"]
    assert len(figure.axes[2].patches) == 4
    with pytest.raises(ArtefactError, match="unknown condition"):
        noisy_eval_figure({"qsnn": noisy_summary().replace({"condition": {"exact": "ideal"}})}, "aer")


def test_the_circuit_is_drawn_by_qiskit_on_a_figure_of_its_size():
    from qspirl.agents.vqc import qiskit_circuit
    from qspirl.hardware.circuit_figure import circuit_figure

    figure = circuit_figure(qiskit_circuit(3, 2).circuit)
    ax = figure.axes[0]
    assert figure.get_figwidth() > figure.get_figheight() > 1  # three wires, two layers: wide, not tall
    labels = {text.get_text() for text in ax.texts}
    assert {"${q}_{0}$", "${q}_{2}$", "H"} <= labels and not any("q}_{3}" in label for label in labels)


def test_the_transpiled_circuit_numbers_reach_the_caption_and_the_files(tmp_path):
    from qspirl.artefacts import read_json
    from qspirl.hardware.circuit_figure import transpiled_circuit, write_circuit_outputs
    from qspirl.hardware.config import HardwareConfig

    summary = transpiled_circuit(3, 2, HardwareConfig(backend="fake_fez", shots=16))
    metrics = summary.metrics
    assert metrics["n_qubits"] == 3 and metrics["logical_count_ops"] == {"crz": 12, "h": 6, "cry": 6}
    assert metrics["two_qubit_gates"] == sum(1 for item in summary.isa.data if item.operation.num_qubits == 2) > 0
    assert metrics["transpiled_depth"] == summary.isa.depth() > metrics["logical_depth"]
    paths = [tmp_path / name for name in ("c.pdf", "c.png", "c.json", "c.rst")]
    write_circuit_outputs(summary, {"config": "test"}, *paths)
    assert paths[0].read_bytes().startswith(b"%PDF") and pixels_vary(paths[1])
    assert read_json(paths[2])["transpiled_depth"] == metrics["transpiled_depth"]
    caption = paths[3].read_text()
    assert f"depth {metrics['transpiled_depth']}, {metrics['two_qubit_gates']} two-qubit gates" in caption
    assert "``fake_fez``" in caption and "3 qubits, 2 layers" in caption


def test_each_new_figure_saves_a_png_whose_pixels_vary(tmp_path):
    from qspirl.hardware.noisy_figure import noisy_eval_figure
    from qspirl.report.seed_figure import seed_study_figure

    per_seed, summary = seed_frames()
    figures = {"seed": seed_study_figure(per_seed, summary),
               "noisy": noisy_eval_figure({"qsnn": noisy_summary()}, "aer")}  # fmt: skip
    for name, figure in figures.items():
        _, png = save_figure(figure, tmp_path / f"{name}.pdf", tmp_path / f"{name}.png")
        assert pixels_vary(png), name


def test_the_figure_modules_are_no_code_of_the_jobs_before_them():
    """Training, evaluation, the hardware rules import none of the figure modules: a change to those
    reruns only the rules that draw (qspirl.pipeline.provenance)."""
    from qspirl.pipeline.provenance import module_closure, package_dir

    jobs = ["qspirl.training.trainer", "qspirl.evaluation.evaluate", "qspirl.hardware.outputs"]
    closure = set(module_closure(jobs, package_dir()))
    drawing = {
        "qspirl.report.training_figure",
        "qspirl.report.seed_figure",
        "qspirl.hardware.noisy_figure",
        "qspirl.hardware.circuit_figure",
        "qspirl.report.hparams_table",
    }
    assert "qspirl.report.figures" in closure and not drawing & closure


# ----------------------------------------------------------------------------------------------
# The paper's fixed-hyperparameter table (its Table III), from a config
# ----------------------------------------------------------------------------------------------


def latex_balanced(tex: str) -> bool:
    """Braces balance and the one environment is a tabular."""
    depth = 0
    for char in tex.replace(r"\{", "").replace(r"\}", ""):
        depth += {"{": 1, "}": -1}.get(char, 0)
        if depth < 0:
            return False
    return depth == 0 and re.findall(r"\\begin\{(\w+)\}", tex) == ["tabular"] == re.findall(r"\\end\{(\w+)\}", tex)


def test_the_defaults_give_the_papers_fixed_hyperparameters():
    from qspirl.report.hparams_table import fixed_hyperparams_latex, fixed_rows
    from qspirl.training.config import TrainConfig

    candidates = {"qtable": [{}], "mlp": [{"activation": "relu"}], "snn": [{}], "qmlp": [{}], "qsnn": [{}]}
    rows = fixed_rows(TrainConfig(), [EnvConfig.for_size(size) for size in (20, 30, 40)], candidates)
    assert not any(row.differs for row in rows)
    tex = fixed_hyperparams_latex(rows)
    assert latex_balanced(tex) and r"\ast" not in tex
    expected = {"Hidden neurons (Classical)": "30", "Hidden neurons (Quantum)": "35", "Qubits $q$": "8",
                "Variational layers $L$": "3", r"$\varepsilon$ (random valid action prob.)": "0.01",
                "Initial temperature $T_0$": "1.0", r"Temperature decay $\lambda_T$ (per env. step)": "0.999",
                r"Minimum temperature $T_{\min}$": "0.05", "Learning rate": "0.005", "Optimizer": "Adam",
                "Gradient clip norm": "1.0", r"Discount factor $\gamma$": "0.9", "Replay buffer capacity": "$10^{5}$",
                "Batch size": "128", "Target network update freq.": "500 steps", "Episodes": "800",
                "Learning start (steps)": "1000", r"Max steps per episode $T_{\max}$": "300",
                "Dynamic obstacle update freq.": "Every 2 agent steps"}  # fmt: skip
    for label, value in expected.items():
        assert f"& {label} & {value} \\\\" in tex, label
    assert tex.count(r"\midrule") == 7 and r"\multirow{4}{*}{\textbf{Exploration}}" in tex


def test_a_changed_config_is_starred_and_listed_where_it_holds():
    from qspirl.report.hparams_table import STAR, fixed_hyperparams_latex, fixed_rows
    from qspirl.training.config import TrainConfig

    train = TrainConfig(episodes=6, batch_size=16, tau_schedule="per_episode")
    envs = [EnvConfig.for_size(20), EnvConfig.for_size(30, max_steps=400)]
    candidates = {"mlp": [{"activation": "relu"}, {"activation": "tanh"}], "qsnn": [{"hidden": 40}, {}]}
    tex = fixed_hyperparams_latex(fixed_rows(train, envs, candidates))
    assert latex_balanced(tex)
    assert f"& Episodes & 6{STAR} \\\\" in tex and f"& Batch size & 16{STAR} \\\\" in tex
    assert f"& Hidden neurons (Quantum) & 35, 40{STAR} \\\\" in tex and "& Hidden neurons (Classical) & 30 \\\\" in tex
    assert f"300 (20$\\times$20); 400 (30$\\times$30){STAR}" in tex
    assert r"Temperature decay $\lambda_T$ (per episode) & 0.999 \\" in tex
    note = tex.splitlines()[-1]
    assert "Episodes 800" in note and "Batch size 128" in note and "Hidden neurons (Quantum) 35" in note


def test_rows_no_configured_agent_fills_are_dashes():
    from qspirl.report.hparams_table import fixed_hyperparams_latex, fixed_rows
    from qspirl.training.config import TrainConfig

    rows = {row.label: row for row in fixed_rows(TrainConfig(), [EnvConfig.for_size(20)], {"qtable": [{}]})}
    assert rows["Qubits $q$"].values == {} and not rows["Qubits $q$"].differs
    assert "& Qubits $q$ & -- \\\\" in fixed_hyperparams_latex(list(rows.values()))
