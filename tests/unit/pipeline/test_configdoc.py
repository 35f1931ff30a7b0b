"""config/README.md is generated from the schema and the library, and every key in it has a meaning."""

from __future__ import annotations

import re
from pathlib import Path

import yaml

from qspirl.pipeline.configdoc import CONFIG, OUT, SCHEMA, generate, main

ROOT = Path(__file__).resolve().parents[3]


def test_the_committed_page_is_the_generated_one():
    committed = (ROOT / OUT).read_text()
    assert committed == generate(ROOT / SCHEMA, ROOT / CONFIG), (
        "config/README.md is stale: python -m qspirl.pipeline.configdoc"
    )


def test_every_key_has_a_row_with_its_meaning():
    """Every row says what its key means, and every key of the schema's sections has a row."""
    page = (ROOT / OUT).read_text()
    rows = re.findall(r"^\| `([^`]+)` \| (.*) \|$", page, flags=re.MULTILINE)
    keys = {key for key, _ in rows}
    assert all(cells.rsplit(" | ", 1)[-1].strip() for _, cells in rows), "a row without a meaning"
    schema = yaml.safe_load((ROOT / SCHEMA).read_text())
    for section in ("train", "selection", "evaluate", "qtable", "figures", "statistics", "report", "hardware"):
        for name in schema["properties"][section]["properties"]:
            assert f"{section}.{name}" in keys
    for name in schema["$defs"]["env_overrides"]["properties"]:
        assert f"env.{name}" in keys
    for name in schema["$defs"]["candidate"]["properties"]:
        assert f"candidates.<agent>[].{name}" in keys


def test_the_defaults_are_the_library_ones():
    page = (ROOT / OUT).read_text()
    assert "| `train.tau_decay` | number ≥ 0 | `0.999` |" in page
    assert "| `env.n_static` | integer ≥ 0 | 20: `6`, 30: `9`, 40: `12` |" in page
    hidden = "| `candidates.<agent>[].hidden` | number, string or boolean, or a list of them |"
    assert f"{hidden} `30` (mlp, snn); `35` (qmlp, qsnn) |" in page
    backend = "| `hardware.backend` | string matching `^[A-Za-z0-9_]+$` |"
    assert f"{backend} `none` | `fake_fez` |" in page  # the schema's default, config.yaml's value


def test_check_says_whether_the_page_is_current(tmp_path, capsys):
    out = tmp_path / "README.md"
    paths = ["--schema", str(ROOT / SCHEMA), "--config", str(ROOT / CONFIG), "--out", str(out)]
    assert (
        main([*paths, "--check"]) == 1
        and "regenerate it with python -m qspirl.pipeline.configdoc" in capsys.readouterr().err
    )
    assert main(paths) == 0 and main([*paths, "--check"]) == 0
