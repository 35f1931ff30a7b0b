"""The library's layers point one way, and each rule's code digest covers only what the rule executes.

Every rule reruns when the digest of the modules its script imports changes
(:mod:`qspirl.pipeline.provenance`), so an upward import, lazy or not, makes a change to a table or a
figure rerun the training jobs. The layers, lowest first: the base modules (constants, errors,
artefacts, numerics, allocator), ``env``, ``agents``, ``training``, ``evaluation``, ``report``, ``hardware``,
``pipeline``.
"""

import subprocess
import sys
from pathlib import Path

import pytest

from qspirl.pipeline.provenance import imported_modules, module_closure, package_dir

ROOT = Path(__file__).resolve().parents[2]
SCRIPTS = ROOT / "workflow" / "scripts"
#: Top-level module or subpackage → its layer; a module may import only its own layer and those below.
LAYERS: dict[str, int] = {
    "qspirl": 0,
    "qspirl.numerics": 0,
    "qspirl.errors": 0,
    "qspirl.constants": 0,
    "qspirl.artefacts": 0,
    "qspirl.allocator": 0,
    "qspirl.env": 1,
    "qspirl.agents": 2,
    "qspirl.training": 3,
    "qspirl.evaluation": 4,
    "qspirl.report": 5,
    "qspirl.hardware": 6,
    "qspirl.pipeline": 7,
    "qspirl.__main__": 8,
}
#: Modules no training, Q-table or evaluation job executes: the tables, figures, ledger and variants.
REPORTING = ("qspirl.report", "qspirl.pipeline.ledger", "qspirl.pipeline.variants")
#: Rule script → the prefixes its closure must not contain (beyond what the layers already forbid).
FORBIDDEN: dict[str, tuple[str, ...]] = {
    "train.py": (*REPORTING, "qspirl.evaluation", "qspirl.hardware", "qspirl.pipeline"),
    "twins.py": (*REPORTING, "qspirl.evaluation", "qspirl.hardware", "qspirl.pipeline"),
    "run_qtable.py": (*REPORTING, "qspirl.evaluation", "qspirl.hardware", "qspirl.pipeline"),
    "export_qtable.py": (*REPORTING, "qspirl.hardware", "qspirl.pipeline"),
    "play.py": (*REPORTING, "qspirl.hardware", "qspirl.pipeline"),
    "select_run.py": (*REPORTING, "qspirl.hardware", "qspirl.pipeline"),
    "hardware.py": ("qspirl.pipeline",),
    "noisy_eval.py": ("qspirl.pipeline",),
    "render_circuit.py": ("qspirl.pipeline",),
    "render_noisy_eval.py": ("qspirl.pipeline",),
}


def modules() -> dict[str, Path]:
    """Every module of the package (``qspirl.x.y``) and its file."""
    root = package_dir()
    found = {}
    for path in sorted(root.rglob("*.py")):
        parts = path.relative_to(root).with_suffix("").parts
        parts = parts[:-1] if parts[-1] == "__init__" else parts
        found[".".join(("qspirl", *parts))] = path
    return found


def layer_of(module: str) -> int:
    """The layer of a module: that of its top-level module or subpackage."""
    parts = module.split(".")
    return LAYERS[".".join(parts[:2])] if len(parts) > 1 else LAYERS[module]


def imports_of(module: str, path: Path) -> set[str]:
    """The package's modules that ``module`` imports anywhere (function-level and TYPE_CHECKING included)."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    known = modules()
    return {name for name in imported_modules(path.read_text(encoding="utf-8"), package) if name in known}


def test_every_module_has_a_layer():
    assert [module for module in modules() if ".".join(module.split(".")[:2]) not in LAYERS] == []


@pytest.mark.parametrize("module", sorted(modules()))
def test_no_module_imports_a_higher_layer(module):
    path = modules()[module]
    upward = sorted(name for name in imports_of(module, path) if layer_of(name) > layer_of(module))
    assert upward == [], f"{module} (layer {layer_of(module)}) imports {upward}"


def test_no_import_cycle():
    graph = {module: imports_of(module, path) - {module} for module, path in modules().items()}
    graph = {module: {name for name in names if name != "qspirl"} for module, names in graph.items()}
    done: set[str] = set()

    def visit(module: str, trail: list[str]) -> None:
        if module in trail:
            raise AssertionError("import cycle: " + " → ".join([*trail[trail.index(module) :], module]))
        if module in done:
            return
        for name in sorted(graph[module]):
            visit(name, [*trail, module])
        done.add(module)

    for module in sorted(graph):
        visit(module, [])


def script_closure(script: str) -> set[str]:
    """The modules whose digest a rule running ``script`` takes as its ``code`` param."""
    source = (SCRIPTS / script).read_text(encoding="utf-8")
    return set(module_closure(imported_modules(source), package_dir()))


@pytest.mark.parametrize("script", sorted(FORBIDDEN))
def test_a_rule_script_executes_only_its_own_layers(script):
    closure = script_closure(script)
    assert closure, script
    assert sorted(name for name in closure if name.startswith(FORBIDDEN[script])) == []


def test_the_training_closure_holds_the_networks_and_no_drawing():
    closure = script_closure("train.py")
    assert {"qspirl.training.trainer", "qspirl.agents.networks", "qspirl.env.grid"} <= closure
    assert not {name for name in closure if "figure" in name or name.endswith(("ledger", "variants"))}


def test_every_rule_script_is_covered():
    """A script not in FORBIDDEN tabulates, draws or runs the ledger: its closure reaches the report layer."""
    for path in sorted(SCRIPTS.glob("*.py")):
        if path.name == "rule_setup.py":
            continue
        closure = script_closure(path.name)
        top = max(layer_of(name) for name in closure)
        assert path.name in FORBIDDEN or top >= LAYERS["qspirl.report"], path.name


def test_no_rule_script_shadows_a_standard_module():
    """A script named like a standard module (``numbers.py``) replaces it wherever the scripts are on the path."""
    names = {path.stem for path in SCRIPTS.glob("*.py")}
    assert sorted(names & sys.stdlib_module_names) == []


@pytest.mark.parametrize("script", ["play.py", "export_qtable.py", "select_run.py"])
def test_the_rules_that_play_copy_or_select_tables_start_without_torch(script):
    """Importing torch costs a job about two seconds; these rules (three of every run's jobs) need numpy only."""
    names = sorted(script_closure(script))
    probe = f"import sys\nfor name in {names!r}:\n    __import__(name)\nprint('torch' in sys.modules)"
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "False", f"{script} imports torch through {names}"
