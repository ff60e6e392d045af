"""The architecture as rules the code must keep: layers, one home per fact, small parts."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
GLX = ROOT / "glx"
MAX_FILE, MAX_FUNCTION = 400, 60
#: package -> the glx packages and modules it must never import (imports only go down)
#: the loop's modules, which no component package may import
LOOP = ("glx.run", "glx.loop", "glx.execution", "glx.build", "glx.report")
RUNS = ("glx.run", "glx.loop", "glx.execution")
FORBIDDEN = {
    "glx.systems": ("glx.models", "glx.planning", "glx.methods", "glx.evaluation", *LOOP),
    "glx.models": ("glx.systems", "glx.planning", "glx.methods", "glx.evaluation", *LOOP),
    "glx.planning": ("glx.systems", "glx.methods", "glx.evaluation", *RUNS, "glx.report"),
    "glx.evaluation": ("glx.planning", "glx.methods", *RUNS, "glx.report"),
    "glx.methods": ("glx.evaluation", *RUNS, "glx.report"),
    # the report reads run dirs through glx.outputs and never rebuilds a run's parts
    "glx.report": ("glx.systems", "glx.models", "glx.planning", "glx.methods",
                   "glx.evaluation", *RUNS, "glx.build"),
    # the study reads run dirs through the report (its methods from the catalog)
    "glx.study": ("glx.systems", "glx.models", "glx.planning", "glx.evaluation", *RUNS,
                  "glx.build"),
}


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(GLX.rglob("*.py")):
        parts = path.relative_to(ROOT).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


def _imports(path: Path) -> set[str]:
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
    return found


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_imports_only_go_down(package):
    bad = {}
    for name, path in _modules().items():
        if name == package or name.startswith(package + "."):
            hits = sorted(i for i in _imports(path)
                          if any(i == f or i.startswith(f + ".") for f in FORBIDDEN[package]))
            if hits:
                bad[name] = hits
    assert not bad, f"{package} imports what lies above it: {bad}"


def test_files_and_functions_stay_small():
    too_long = []
    for name, path in _modules().items():
        source = path.read_text()
        if len(source.splitlines()) > MAX_FILE:
            too_long.append(f"{name}: {len(source.splitlines())} lines")
        for node in ast.walk(ast.parse(source)):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                n = node.end_lineno - node.lineno + 1
                if n > MAX_FUNCTION:
                    too_long.append(f"{name}.{node.name}: {n} lines")
    assert not too_long, (f"over {MAX_FILE} lines a file or {MAX_FUNCTION} a function: "
                          f"{too_long}")


def test_run_dir_file_names_have_one_home():
    """Only glx.outputs spells the run dir's file names (everything else imports them)."""
    from glx import outputs

    names = [outputs.CONFIG, outputs.DESCRIPTION, outputs.METRICS, outputs.DATA,
             outputs.MODEL, outputs.CHECKPOINT, outputs.PATHS, outputs.TENSORBOARD,
             outputs.HYDRA, outputs.HYDRA_CONFIG, outputs.HYDRA_OVERRIDES, "overrides.yaml"]
    pattern = re.compile("|".join(rf"[\"']{re.escape(n)}[\"']" for n in names))
    spelled = [f"{p.relative_to(ROOT)}:{i}" for p in [*GLX.rglob("*.py"),
                                                       *(ROOT / "benchmarks").glob("*.py")]
               if p.name != "outputs.py"
               for i, line in enumerate(p.read_text().splitlines(), 1) if pattern.search(line)]
    assert not spelled, f"run-dir file names spelled outside glx/outputs.py: {spelled}"


def test_record_families_are_record_fields():
    import dataclasses

    from glx.outputs import DIMENSION_METRICS, SCALAR_METRICS, Record
    from glx.report.tables import TITLES

    fields = {f.name for f in dataclasses.fields(Record)}
    assert set(DIMENSION_METRICS) | set(SCALAR_METRICS) <= fields
    assert set(TITLES) == set(DIMENSION_METRICS) | set(SCALAR_METRICS)


def test_the_method_list_comes_from_conf():
    """Every conf/method/ option is listed once, in the order its class gives."""
    from glx.methods.catalog import method_class, method_names

    names = method_names()
    assert sorted(names) == sorted(p.stem for p in (ROOT / "conf" / "method").glob("*.yaml"))
    orders = [method_class(n).order for n in names]
    assert orders == sorted(orders) and names[0] == "random"
    for n in names:
        cls = method_class(n)
        assert cls.label == n and cls.family in ("baseline", "separate", "information",
                                                 "global-local")


def test_the_paper_s_methods_are_marked_by_their_classes():
    """Tables and the study tell the paper's methods from new ones by ``Method.in_paper``."""
    from glx.methods.catalog import (
        field_methods,
        method_class,
        method_names,
        new_methods,
        paper_methods,
    )

    assert paper_methods() == ["sepa", "info", "glob", "iglob"]  # the paper's order
    assert field_methods() == ["greedy", "rhc", "opax", "imspe"]
    assert set(new_methods()) == {n for n in method_names()
                                  if n not in (*paper_methods(), *field_methods(), "random")}
    assert method_class("random").family == "baseline" and not method_class("random").in_paper


def _glx_module_names(tree: ast.AST) -> set[str]:
    """The names a script binds to glx modules (``import glx.x as y``, ``from glx.a import
    b`` where ``b`` is a module)."""
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.asname or a.name.split(".")[0] for a in node.names
                      if a.name.startswith("glx")}
        elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("glx"):
            names |= {a.asname or a.name for a in node.names
                      if (GLX / Path(*node.module.split(".")[1:]) / f"{a.name}.py").is_file()}
    return names


def test_benchmarks_use_public_glx_names_and_patch_nothing():
    """A benchmark observes glx through its public API: no ``_private`` name imported or
    reached, no attribute of a glx module reassigned, no monkeypatching."""
    bad = []
    for path in sorted((ROOT / "benchmarks").glob("*.py")):
        tree = ast.parse(path.read_text())
        modules = _glx_module_names(tree)
        for node in ast.walk(tree):
            where = f"{path.name}:{getattr(node, 'lineno', '?')}"
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("glx"):
                bad += [f"{where} imports {a.name}" for a in node.names
                        if a.name.startswith("_") or "._" in node.module]
            elif isinstance(node, ast.Attribute) and node.attr.startswith("_") and \
                    isinstance(node.value, ast.Name) and node.value.id in modules:
                bad.append(f"{where} reaches {node.value.id}.{node.attr}")
            elif isinstance(node, ast.Assign | ast.AugAssign):
                targets = node.targets if isinstance(node, ast.Assign) else [node.target]
                bad += [f"{where} reassigns {t.value.id}.{t.attr}" for t in targets
                        if isinstance(t, ast.Attribute) and isinstance(t.value, ast.Name)
                        and t.value.id in modules]
            elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and \
                    node.func.id == "setattr":
                bad.append(f"{where} calls setattr")
    assert not bad, f"benchmarks reach into glx's internals: {bad}"


def test_a_module_with_module_scoped_fixtures_keeps_its_tests_in_one_worker():
    """``pytest`` spreads tests over the cores one by one (pyproject's addopts); a module
    whose fixtures are module-scoped (a sweep, a finished run) is marked to stay in one
    worker, or every worker that gets one of its tests builds them again."""
    mark = "pytestmark = pytest.mark.xdist_group(__name__)"

    def marked(tree: ast.Module) -> bool:  # the statement itself, not its text in a docstring
        return any(isinstance(node, ast.Assign) and ast.unparse(node) == mark
                   for node in tree.body)

    unmarked = [p.name for p in sorted((ROOT / "tests").glob("test_*.py"))
                if re.search(r"scope=[\"'](module|session)[\"']", p.read_text())
                and not marked(ast.parse(p.read_text()))]
    assert not unmarked, f"module-scoped fixtures without `{mark}`: {unmarked}"
