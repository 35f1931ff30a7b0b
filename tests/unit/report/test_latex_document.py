"""The reproduction report as a document: engine, sections, status and compilation (with a fake engine)."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from qspirl.errors import ConfigError, QspirlError
from qspirl.report.latex_document import compile_command, compile_report, find_engine, report_status, sections_latex

# A stand-in for latexmk: writes <stem>.pdf and an aux file into -outdir=..., or fails on request.
FAKE_LATEXMK = """#!/bin/sh
for arg in "$@"; do
  case "$arg" in -outdir=*) out="${arg#-outdir=}" ;; *.tex) source="$arg" ;; esac
done
if grep -q FAIL "$source"; then echo "! Undefined control sequence."; exit 12; fi
printf '%%PDF-1.5 fake\\n' > "$out/${source%.tex}.pdf"
touch "$out/${source%.tex}.aux"
"""


def test_find_engine():
    on_path = {"tectonic": "/usr/bin/tectonic"}.get
    assert find_engine("auto", which=on_path) == "tectonic"
    assert find_engine("auto", which=lambda name: f"/usr/bin/{name}") == "latexmk"
    assert find_engine("auto", which=lambda name: None) is None
    assert find_engine("none", which=on_path) is None
    assert find_engine("tectonic", which=on_path) == "tectonic"
    with pytest.raises(ConfigError, match="latexmk is not on PATH"):
        find_engine("latexmk", which=on_path)
    with pytest.raises(ConfigError, match="report.engine='pdflatex' is unknown"):
        find_engine("pdflatex", which=on_path)


def test_sections_switch_on_what_the_run_has_in_a_fixed_order():
    text = sections_latex(["noisy", "circuit", "hardware"])
    assert text.splitlines()[1:-1] == [r"\qshardwaretrue", r"\qscircuittrue", r"\qsnoisytrue"]
    assert sections_latex([]).splitlines()[1:] == [r"\newcommand{\trainingCurves}{}"]
    with pytest.raises(ConfigError, match="unknown"):
        sections_latex(["appendix"])


def test_training_curves_one_figure_per_environment():
    curves = sections_latex([], envs=[20, 40]).splitlines()[-1]
    assert curves == r"\newcommand{\trainingCurves}{\curveFigure{20}\curveFigure{40}}"
    source = (Path(__file__).parents[3] / "workflow/report/reproduction.tex").read_text()
    assert r"\newcommand{\curveFigure}[1]" in source and "{training_curves_#1.pdf}" in source


def test_compile_commands():
    assert compile_command("latexmk", "report.tex", "/tmp/x") == [
        "latexmk", "-pdf", "-interaction=nonstopmode", "-halt-on-error", "-outdir=/tmp/x", "report.tex",
    ]  # fmt: skip
    assert compile_command("tectonic", "report.tex", "/tmp/x") == ["tectonic", "--outdir", "/tmp/x", "report.tex"]
    with pytest.raises(ConfigError):
        compile_command("pdflatex", "report.tex", "/tmp/x")


def test_status_says_how_to_compile_by_hand():
    status = report_status(None, "results/paper/report.tex", "results/paper/report.pdf", ["hardware"])
    assert status["pdf"] is None and status["engine"] is None and status["sections"] == ["hardware"]
    assert status["compile"].startswith("cd results/paper && latexmk -pdf report.tex")
    compiled = report_status("latexmk", "results/paper/report.tex", "results/paper/report.pdf", [])
    assert compiled["pdf"] == "results/paper/report.pdf" and "report_pdf" in compiled["note"]


@pytest.fixture
def fake_latexmk(tmp_path, monkeypatch) -> Path:
    """A fake latexmk first on PATH."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    script = bin_dir / "latexmk"
    script.write_text(FAKE_LATEXMK)
    script.chmod(script.stat().st_mode | stat.S_IEXEC)
    monkeypatch.setenv("PATH", f"{bin_dir}{os.pathsep}{os.environ['PATH']}")
    return script


def test_compile_report_leaves_only_the_pdf_beside_the_source(tmp_path, fake_latexmk):
    paper = tmp_path / "paper"
    paper.mkdir()
    (paper / "report.tex").write_text(r"\documentclass{article}")
    compile_report(paper / "report.tex", paper / "report.pdf", "latexmk")
    assert (paper / "report.pdf").read_bytes().startswith(b"%PDF")
    assert sorted(path.name for path in paper.iterdir()) == ["report.pdf", "report.tex"]


def test_a_failed_compilation_names_the_engine_and_quotes_its_output(tmp_path, fake_latexmk):
    (tmp_path / "report.tex").write_text("FAIL")
    with pytest.raises(QspirlError, match=r"latexmk could not compile .*exit 12[\s\S]*Undefined control sequence"):
        compile_report(tmp_path / "report.tex", tmp_path / "report.pdf", "latexmk")
    assert not (tmp_path / "report.pdf").exists()
