"""The package's structure: no import cycle, no module importing the package root (the edge the
import contracts of pyproject.toml drop because grimp cannot see the compiled core), imports
inside functions only where they defer an optional extra, no state vector read by raw index, and
every public name of the documentation still importable (moved ones through an alias)."""

from __future__ import annotations

import ast
import importlib
import re
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGE = REPO / "python" / "propfail"

#: What an import inside a function may bring in: an optional extra (or a module that imports one
#: at its top: `training.rl` stable-baselines3, `render._scene` pygame).
DEFERRED_OK = ("torch", "stable_baselines3", "sb3_contrib", "pygame", "ray", "matplotlib", "numba", "imageio", "cma", "tqdm", "rliable", "onnx", "onnxruntime",
               "propfail.training.rl", "propfail.render._scene")


def _modules(root: Path = PACKAGE) -> dict[str, Path]:
    mods = {}
    for p in sorted(root.rglob("*.py")):
        name = ".".join(p.relative_to(root.parent).with_suffix("").parts)
        mods[name.removesuffix(".__init__")] = p
    return mods


def _imports(name: str, path: Path, mods: dict[str, Path]) -> list[tuple[str, int, bool]]:
    """(imported module inside the package or an external top-level name, line, inside a function)."""
    known = set(mods) | {"propfail._core"}
    is_pkg = path.name == "__init__.py"
    out: list[tuple[str, int, bool]] = []

    def visit(node: ast.AST, in_function: bool) -> None:
        for child in ast.iter_child_nodes(node):
            inner = in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef))
            if isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
                continue
            if isinstance(child, ast.Import):
                out.extend((a.name, child.lineno, in_function) for a in child.names)
            elif isinstance(child, ast.ImportFrom):
                if child.level:
                    base = name.split(".") if is_pkg else name.split(".")[:-1]
                    base = base[:len(base) - (child.level - 1)]
                    mod = ".".join(base + ([child.module] if child.module else []))
                else:
                    mod = child.module or ""
                subs = [f"{mod}.{a.name}" for a in child.names]
                if all(s in known for s in subs):
                    out.extend((s, child.lineno, in_function) for s in subs)
                else:
                    out.append((mod, child.lineno, in_function))
            visit(child, inner)

    visit(ast.parse(path.read_text()), False)
    return out


def _graph() -> dict[str, set[str]]:
    mods = _modules()
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for m, p in mods.items():
        for target, _, _ in _imports(m, p, mods):
            while target and target not in mods and target != "propfail._core":
                target = target.rpartition(".")[0]
            if target in mods and target != m:
                graph[m].add(target)
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def connect(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in graph:
        if v not in index:
            connect(v)
    return out


def test_no_import_cycle():
    assert _cycles(_graph()) == []


def test_the_cycle_check_finds_one():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_module_imports_the_package_root():
    graph = _graph()
    offenders = sorted(m for m, deps in graph.items() if "propfail" in deps and m != "propfail")
    assert offenders == [], "import the module that defines a name (propfail._layout, propfail._core), not propfail"


def test_imports_inside_functions_only_defer_an_optional_extra():
    mods = _modules()
    bad = []
    for m, p in mods.items():
        for target, line, in_function in _imports(m, p, mods):
            if in_function and not any(target == ok or target.startswith(ok + ".") for ok in DEFERRED_OK):
                bad.append(f"{p.relative_to(REPO)}:{line}: {target}")
    assert bad == []


def test_import_contracts_hold():
    lint = Path(sys.executable).with_name("lint-imports")
    if not lint.exists():
        pytest.skip("import-linter (the test extra) is not installed")
    proc = subprocess.run([str(lint)], cwd=REPO, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout[-3000:]


#: A read of the state vector (`BatchEnv.states()`, 17 values) by a column number: use `STATE`.
#: Either on the call (`states()[:, 2]`) or on an array named after states (`states[:, 0:3]`,
#: `state[3:6]`); a row index (`states[0]`) is an env's row, not a column.
RAW_STATE_READ = re.compile(r"states\(\)\s*\[\s*(\.\.\.|:)\s*,\s*-?\d|\b\w*states?\b\[(?:[^\]\n]*,\s*-?\d+(?::\d+)?|-?\d+:\d+)\]")


def test_no_state_vector_read_by_raw_index():
    files = [p for d in ("python", "training", "benchmarks", "tests") for p in (REPO / d).rglob("*.py") if p.name != "test_layers.py"]
    hits = [f"{p.relative_to(REPO)}:{i}" for p in files for i, line in enumerate(p.read_text().splitlines(), 1)
            if RAW_STATE_READ.search(line)]
    assert hits == []
    assert RAW_STATE_READ.search("z = batch.states()[:, 2]") and not RAW_STATE_READ.search("x = batch.states()[0]")
    assert RAW_STATE_READ.search("p = states[i, 0:3]") and RAW_STATE_READ.search("v = state[3:6]")
    assert not RAW_STATE_READ.search("row = states[k]") and not RAW_STATE_READ.search('z = states[:, STATE["pos"]][:, 2]')


def test_state_layout_names_the_state_vector():
    import propfail

    assert list(propfail.STATE) == ["pos", "vel", "quat", "rates", "prop_speeds"]
    assert sum(s.stop - s.start for s in propfail.STATE.values()) == 17


#: Public names the documentation has named (the README's and its examples'), each importable;
#: the second group moved and must keep working through an alias.
PUBLIC = ["propfail.EnvConfig", "propfail.OBS", "propfail.Vehicle", "propfail.load_policy", "propfail.register_envs",
          "propfail.analysis", "propfail.baselines.LqrPolicy", "propfail.baselines.RecoveryController",
          "propfail.envs.DEFAULT_REWARD", "propfail.envs.QuadrocopterEnv", "propfail.envs.QuadrocopterVectorEnv",
          "propfail.paper", "propfail.policies.LqrPolicy", "propfail.sb3.PropfailVecEnv", "propfail.training.imitation",
          "propfail.training.search", "propfail.training.evaluation.Scenario", "propfail.training.evaluation.run_scenario"]
MOVED = {"propfail.spinup.SpinUpPolicy": "propfail.policies.spinup.SpinUpPolicy",
         "propfail.spinup.SpinUpSchedule": "propfail.policies.spinup.SpinUpSchedule",
         "propfail.planner.PlannedSpinUp": "propfail.policies.spinup.PlannedSpinUp",
         "propfail.planner.PlanConfig": "propfail.policies.spinup.PlanConfig",
         "propfail.policies.spinup_handover.DetectedSpinUp": "propfail.policies.spinup.DetectedSpinUp",
         "propfail.training.metrics.ARREST": "propfail.envs.success.ARREST",
         "propfail.training.metrics.SuccessRule": "propfail.envs.success.SuccessRule",
         "propfail.training.search.SearchSpace": "propfail.policies.spinup.space.SearchSpace",
         "propfail.render.animate.main": "propfail.cli.animate.main",
         "propfail.training.evaluate_cli.main": "propfail.cli.evaluate.main",
         "propfail.policies.arguments.rate_hz": "propfail._arguments.rate_hz"}


def _resolve(dotted: str):
    parts = dotted.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        for attr in parts[i:]:
            obj = getattr(obj, attr)
        return obj
    raise ImportError(dotted)


@pytest.mark.parametrize("name", PUBLIC)
def test_public_name_imports(name):
    assert _resolve(name) is not None


@pytest.mark.parametrize("old,new", sorted(MOVED.items()))
def test_moved_name_is_an_alias(old, new):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        assert _resolve(old) is _resolve(new)


def test_an_alias_warns_in_a_fresh_interpreter():
    code = "import warnings; warnings.simplefilter('error'); import propfail.spinup"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode != 0 and "DeprecationWarning" in proc.stderr and "propfail.policies.spinup.law" in proc.stderr
