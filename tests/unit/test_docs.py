"""docs/ and CITATION.cff: links that resolve, config keys that exist, a citation of this version."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import pytest
import yaml

import qspirl
from qspirl.report.paper_results import PAPER_SOURCE

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
PAGES = sorted(DOCS.glob("*.md"))
#: Pages that are not a topic of the paper: the index, the ledger, how-tos and the running of it.
NOT_TOPICS = (
    *("README.md", "ledger.md", "adding-an-agent.md", "choices.md", "cli.md", "pipeline.md"),
    *("reliability.md", "results.md", "search_qsnn20.md", "search_snn20.md", "search_snn30.md", "setup.md"),
    "slurm.md",
)
TOPICS = [page for page in PAGES if page.name not in NOT_TOPICS]
#: Every Markdown page of the repository whose relative links must resolve.
MARKDOWN = [ROOT / "README.md", *PAGES, *(ROOT / name / "README.md" for name in ("benchmarks", "config", "results"))]
LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")
#: A config key in backticks: a top-level section of the schema (or a ledger switch's hparams.) and a dotted path.
SECTIONS = [*yaml.safe_load((ROOT / "config/schema/config.schema.yaml").read_text())["properties"], "hparams"]
KEY = re.compile(r"`((?:" + "|".join(SECTIONS) + r")(?:\.[A-Za-z_0-9<>\[\]]+)+)`")


def test_citation_cites_this_version_and_the_paper():
    citation = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    version = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    assert citation["cff-version"] == "1.2.0" and citation["title"] == "qspirl" and citation["license"] == "MIT"
    assert citation["version"] == version == qspirl.__version__
    assert citation["message"] and citation["authors"]
    paper = citation["preferred-citation"]
    assert paper["title"] == PAPER_SOURCE.split(",")[0]
    assert paper["type"] == "article" and isinstance(paper["year"], int)
    assert [author["family-names"] for author in paper["authors"]] == [
        "Altrabulsi", "Innan", "Marchisio", "Kashif", "Shafique"
    ]  # fmt: skip
    assert all(re.fullmatch(r"https://orcid\.org/\d{4}-\d{4}-\d{4}-\d{3}[\dX]", a["orcid"]) for a in paper["authors"])


def test_every_page_is_in_the_index_and_names_its_section():
    index = (DOCS / "README.md").read_text()
    for page in PAGES:
        if page.name != "README.md":
            assert f"]({page.name})" in index, f"docs/README.md does not link {page.name}"
    for page in TOPICS:
        assert re.search(r"^Paper: §I[IV]+-[A-F]", page.read_text(), flags=re.MULTILINE), page.name
        assert "## Where the paper is silent" in page.read_text(), page.name


def anchor(heading: str) -> str:
    """GitHub's anchor of a Markdown heading: lower case, punctuation dropped, spaces as hyphens."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def test_every_topic_page_points_to_its_section_of_the_choices():
    """The deviations and choices live in docs/choices.md alone; each topic page links its section there."""
    sections = {anchor(h) for h in re.findall(r"^## (.+)$", (DOCS / "choices.md").read_text(), flags=re.MULTILINE)}
    for page in TOPICS:
        silent = page.read_text().split("## Where the paper is silent", 1)[1]
        targets = re.findall(r"\]\(choices\.md#([^)]+)\)", silent)
        assert targets and all(t in sections for t in targets), f"{page.name} does not link its section of choices.md"
        assert "\n|---|" not in silent, f"{page.name} repeats a table of choices that docs/choices.md holds"


@pytest.mark.parametrize("page", MARKDOWN, ids=lambda page: str(page.relative_to(ROOT)))
def test_every_relative_link_of_the_markdown_points_to_a_file(page):
    """A link to a file names one that exists, and a link to a section names a heading of that file."""
    name = page.relative_to(ROOT)
    for target in LINK.findall(page.read_text()):
        if not target.startswith(("http:", "https:", "mailto:")):
            assert (page.parent / target).resolve().exists(), f"{name} links {target}, which does not exist"
    for target, fragment in re.findall(r"\]\(([^)#\s:]*)#([^)\s]+)\)", page.read_text()):
        linked = (page.parent / target) if target else page
        headings = {anchor(heading) for heading in re.findall(r"^#+ (.+)$", linked.read_text(), flags=re.MULTILINE)}
        assert fragment in headings, f"{name} links {target}#{fragment}, a section that does not exist"


@pytest.mark.parametrize("page", [*PAGES, ROOT / "config" / "README.md"], ids=lambda page: page.name)
def test_links_resolve_inside_the_repository(page):
    text = page.read_text()
    for target in LINK.findall(text):
        assert not target.startswith(("http:", "https:", "/")), f"{page.name} links outside the repository: {target}"
        assert (page.parent / target).resolve().exists(), f"{page.name} links {target}, which does not exist"
    assert "SPEC" not in text and "/work/" not in text


def test_config_keys_named_in_the_docs_exist():
    """Every `section.key` a page names is a row of config/README.md (a switch `hparams.x` is the
    hyperparameter `candidates.<agent>[].x`; `env_by_size.<size>.x` is `env.x`)."""
    keys = set(re.findall(r"^\| `([^`]+)` \|", (ROOT / "config" / "README.md").read_text(), flags=re.MULTILINE))
    for page in PAGES:
        for key in KEY.findall(page.read_text()):
            key = re.sub(r"^hparams\.", "candidates.<agent>[].", key)
            key = re.sub(r"^env_by_size\.<size>\.", "env.", key)
            assert key in keys, f"{page.name} names `{key}`, which no config has"


def test_the_ledger_page_lists_every_shipped_switch():
    page = (DOCS / "ledger.md").read_text()
    for name in ("ablation.yaml", "ablation_quick.yaml", "ablation_defaults.yaml", "smoke.yaml"):
        for variant in yaml.safe_load((ROOT / "config" / name).read_text())["ablation"]["variants"]:
            assert f"| `{variant['switch']}`" in page, f"docs/ledger.md lacks {variant['switch']}"


def test_the_adding_an_agent_page_names_every_file_that_spells_out_an_agent():
    page = (DOCS / "adding-an-agent.md").read_text()
    src = ROOT / "src"
    spelled = [path for path in sorted((src / "qspirl").rglob("*.py")) if re.search(r"\bqmlp\b", path.read_text())]
    assert len(spelled) >= 5
    for path in spelled:
        module = ".".join(path.relative_to(src).with_suffix("").parts)
        named = path.relative_to(ROOT).as_posix() in page or f"`{module}." in page
        assert named, f"docs/adding-an-agent.md does not name {path.relative_to(ROOT)}, which spells out agents"
    for path in [*(ROOT / "config").glob("*.yaml"), *(ROOT / "config" / "schema").glob("*.yaml")]:
        if re.search(r"\bqmlp\b", path.read_text()):
            assert path.name in page, f"docs/adding-an-agent.md does not name {path.name}"


def test_results_readme_and_the_readme_hold_no_stale_text():
    assert "\\n" not in (ROOT / "results" / "README.md").read_text()
    readme = (ROOT / "README.md").read_text()
    counts = re.findall(r"\b\d[\d,]* (?:Slurm )?jobs\b(?! at once)", readme)
    assert not counts, f"job counts go stale: let snakemake -n count them, not {counts}"


def test_the_masked_agent_of_the_environment_page_runs(capsys):
    page = (DOCS / "environment.md").read_text()
    code = page.split("## Observation, action mask, frames", 1)[1].split("```python\n", 1)[1].split("```", 1)[0]
    exec(compile(code, "docs/environment.md", "exec"), {})
    outcome, steps = capsys.readouterr().out.split()
    assert outcome in ("goal", "static", "dynamic", "timeout") and int(steps) >= 1
