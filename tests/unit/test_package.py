"""Packaging: a light ``import qspirl``, a core that works without the extras, and the lock pins all."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

import qspirl
from qspirl.agents.vqc import pennylane_qnode, qiskit_circuit, z_observables
from qspirl.errors import MissingExtraError, import_extra

ROOT = Path(__file__).resolve().parents[2]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
#: The modules of the extras; the core library must import without any of them.
EXTRA_MODULES = ("snakemake", "qiskit", "qiskit_aer", "qiskit_ibm_runtime", "pennylane", "norse")
CORE_MODULES = (
    "env.grid", "env.state", "env.layout", "agents.networks", "agents.vqc", "agents.hparams",
    "agents.exploration", "agents.replay", "training.trainer", "training.config", "training.qtable",
    "training.tabular", "training.dqn", "evaluation.evaluate", "evaluation.metrics", "evaluation.selection",
    "evaluation.stats", "report.tables", "report.figures", "pipeline.config", "pipeline.cli", "artefacts",
    "constants",
)  # fmt: skip
#: What planning the workflow must not import: the networks' and the circuits' packages.
HEAVY_MODULES = ("torch", "snntorch", "pennylane", "qiskit", "qiskit_aer", "qiskit_ibm_runtime")


def run_python(code: str) -> subprocess.CompletedProcess:
    """``code`` in a fresh interpreter that imports this checkout's qspirl."""
    env = {**os.environ, "PYTHONPATH": str(Path(qspirl.__file__).parents[1])}
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)


def name(requirement: str) -> str:
    """The normalised distribution name of a requirement such as ``torch==2.13.0`` or ``qspirl[dev]``."""
    return re.sub(r"[-_.]+", "-", re.match(r"[A-Za-z0-9._-]+", requirement).group()).lower()


def test_import_registers_the_env_without_torch_or_matplotlib_and_renders_without_torch():
    result = run_python(
        "import sys, gymnasium, qspirl\n"
        "print(sorted(m for m in ('torch', 'matplotlib') if m in sys.modules))\n"
        "env = gymnasium.make(qspirl.ENV_ID, render_mode='rgb_array')\n"
        "env.reset(seed=0)\n"
        "print(env.render().shape, 'torch' in sys.modules)\n"
    )
    assert result.stdout.splitlines() == ["[]", "(400, 400, 3) False"]


def planner_modules() -> list[str]:
    """The qspirl modules that the Snakefile and workflow/rules/*.smk import while the DAG is built."""
    sources = [ROOT / "Snakefile", *sorted((ROOT / "workflow" / "rules").glob("*.smk"))]
    pattern = re.compile(r"^(?:from|import) (qspirl[.\w]*)", re.MULTILINE)
    return sorted({module for path in sources for module in pattern.findall(path.read_text())})


def test_planning_the_workflow_imports_neither_torch_nor_the_quantum_packages():
    modules = planner_modules()
    assert {"qspirl.pipeline.config", "qspirl.constants"} <= set(modules)
    result = run_python(
        f"import sys\nimport {', '.join(modules)}\n"
        f"print(sorted({{m.split('.')[0] for m in sys.modules}} & set({HEAVY_MODULES!r})))\n"
    )
    assert result.stdout.splitlines() == ["[]"], f"importing {modules} loads {result.stdout.strip()}"


def test_the_q_table_job_starts_without_pandas_or_pyarrow():
    """run_qtable, one job per trained run, writes arrays only: the Parquet stack is no part of its start."""
    script = (ROOT / "workflow" / "scripts" / "run_qtable.py").read_text()
    modules = sorted(set(re.findall(r"^from (qspirl[.\w]*) import", script, re.MULTILINE)))
    assert "qspirl.training.conversion" in modules
    result = run_python(
        f"import sys\nimport {', '.join(modules)}\n"
        "print(sorted({m.split('.')[0] for m in sys.modules} & {'pandas', 'pyarrow', 'torch'}))\n"
    )
    assert result.stdout.splitlines() == ["['torch']"]


def test_the_core_library_imports_and_runs_without_the_extras():
    blocked = "".join(f"sys.modules[{module!r}] = None\n" for module in EXTRA_MODULES)
    imports = "".join(f"import qspirl.{module}\n" for module in CORE_MODULES)
    result = run_python(
        f"import sys\n{blocked}{imports}"
        "from qspirl.pipeline.cli import main\n"
        "main(['params'])\n"
        "try:\n    qspirl.agents.vqc.pennylane_qnode()\n"
        "except qspirl.errors.MissingExtraError as exc:\n    print(exc)\n"
    )
    lines = result.stdout.splitlines()
    assert lines[0].split() == ["qtable", "12800"]
    assert lines[-1] == "the PennyLane reference circuit needs pennylane: pip install 'qspirl[reference]'"


@pytest.mark.parametrize(
    "module,call,extra",
    [("pennylane", pennylane_qnode, "reference"), ("qiskit", qiskit_circuit, "hardware"),
     ("qiskit", z_observables, "hardware")],
)  # fmt: skip
def test_a_missing_extra_names_what_to_install(monkeypatch, module, call, extra):
    monkeypatch.setitem(sys.modules, module, None)
    with pytest.raises(MissingExtraError, match=re.escape(f"needs {module}: pip install 'qspirl[{extra}]'")):
        call()


def test_a_dependency_missing_inside_an_installed_extra_is_not_disguised(tmp_path, monkeypatch):
    (tmp_path / "extra_with_a_broken_dependency.py").write_text("import qspirl_test_no_such_module\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(ModuleNotFoundError) as caught:
        import_extra("extra_with_a_broken_dependency", "hardware", "the test")
    assert caught.type is ModuleNotFoundError and caught.value.name == "qspirl_test_no_such_module"


def test_core_dependencies_leave_the_pipeline_the_hardware_and_the_reference_to_extras():
    project = PYPROJECT["project"]
    core = {name(requirement) for requirement in project["dependencies"]}
    extras = {extra: {name(r) for r in rs} for extra, rs in project["optional-dependencies"].items()}
    assert core.isdisjoint({"snakemake", "snakemake-executor-plugin-slurm", "qiskit", "qiskit-aer",
                            "qiskit-ibm-runtime", "pennylane", "norse", "pytest"})  # fmt: skip
    assert extras["workflow"] == {"snakemake", "snakemake-executor-plugin-slurm"}
    assert extras["hardware"] == {"qiskit", "qiskit-aer", "qiskit-ibm-runtime", "pylatexenc"}
    assert extras["reference"] == {"pennylane", "norse"}
    assert {"pytest", "hypothesis"} <= extras["dev"]


def test_the_lock_pins_the_core_and_every_extra():
    locked = {name(line) for line in (ROOT / "environment.lock").read_text().splitlines() if "==" in line}
    project = PYPROJECT["project"]
    wanted = [*project["dependencies"], *(r for rs in project["optional-dependencies"].values() for r in rs)]
    assert {name(requirement) for requirement in wanted} - {"qspirl"} <= locked
    assert "'.[workflow,hardware,reference,video,dev]'" in (ROOT / "Makefile").read_text()


def test_the_lock_pins_torch_by_version_alone_so_either_build_installs():
    lock = [line.strip() for line in (ROOT / "environment.lock").read_text().splitlines() if "==" in line]
    assert "torch==2.13.0" in lock  # no local tag: pip takes +cpu where on offer, else the CUDA build
    assert [line for line in lock if "+" in line or re.match(r"(nvidia|cuda)-|triton==", line, re.IGNORECASE)] == []


def test_ruff_is_pinned_alike_in_the_lock_and_the_dev_extra_and_make_lint_runs_both_checks():
    dev = [r for r in PYPROJECT["project"]["optional-dependencies"]["dev"] if name(r) == "ruff"]
    locked = [line.strip() for line in (ROOT / "environment.lock").read_text().splitlines() if name(line) == "ruff"]
    assert len(locked) == 1 and "==" in locked[0] and dev == locked
    ruff = PYPROJECT["tool"]["ruff"]
    assert ruff["line-length"] == 120 and ruff["target-version"] == "py311"
    assert {"E", "F", "W", "I", "B", "UP"} <= set(ruff["lint"]["select"])
    lint = re.search(r"^lint:.*?(?=^\S)", (ROOT / "Makefile").read_text() + "\n.", re.M | re.S).group()
    assert all(check in lint for check in ("snakemake --lint", "snakefmt --check", "ruff check", "ruff format --check"))
    assert "make lint" in (ROOT / ".ci" / "run").read_text()


def test_the_licence_is_an_spdx_expression_with_its_file():
    project = PYPROJECT["project"]
    assert project["license"] == "MIT" and project["license-files"] == ["LICENSE"]
    assert (ROOT / "LICENSE").read_text().startswith("MIT License")
    assert "setuptools>=77" in PYPROJECT["build-system"]["requires"]  # PEP 639 strings need 77


@pytest.mark.skipif(shutil.which("make") is None, reason="needs make")
def test_make_paper_ends_by_saying_where_the_report_is_or_how_to_get_a_tex_engine(tmp_path):
    def notice() -> str:
        argv = ["make", "-s", "-C", str(ROOT), "report-notice", f"REPORT={tmp_path / 'report'}"]
        return subprocess.run(argv, capture_output=True, text=True, check=True).stdout.strip()

    (tmp_path / "report.tex").write_text("")
    assert notice() == (
        f"report: {tmp_path / 'report.tex'}; no TeX engine (latexmk or tectonic) was found to build "
        f"{tmp_path / 'report.pdf'}: install one with 'sudo apt-get install latexmk texlive-latex-recommended "
        "texlive-latex-extra' and rerun make paper"
    )
    (tmp_path / "report.pdf").write_text("")
    os.utime(tmp_path / "report.tex", (0, 0))
    assert notice() == f"report: {tmp_path / 'report.pdf'}"
    makefile = (ROOT / "Makefile").read_text()
    for target in ("paper", "smoke"):
        recipe = re.search(rf"^{target}:.*?(?=^\S)", makefile, re.M | re.S).group()
        assert recipe.rstrip().endswith("report-notice")
    assert (
        "sudo apt-get install latexmk texlive-latex-recommended texlive-latex-extra" in (ROOT / "README.md").read_text()
    )
