"""The repository stands alone: no machine paths, no lab notebook under version control, every
cited run record, document and figure present, and the learning-curve figures regenerate from
`results/runs/`. What ships is what is used: the shipped policy folders hold no training logs and
no retired policies, every run record is cited, and every data file a script reads is in `data/`.
Plain file checks (no torch, no extension; matplotlib for the figures).

The tracked-file checks use `git ls-files` and are skipped outside a git checkout (e.g. an
unpacked sdist); the others read the working tree.
"""

from __future__ import annotations

import fnmatch
import glob
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent

# Built from pieces so that this file does not match itself.
_ROOTS = ("work", "root", "home", "tmp", "Users")
ABSOLUTE_PATH = re.compile(r"(?<![\w.~-])/(?:" + "|".join(_ROOTS) + r")/")
BINARY_SUFFIXES = {".png", ".jpg", ".jpeg", ".gif", ".pdf", ".zip", ".pkl", ".so", ".pyd", ".whl", ".gz", ".npz", ".npy"}
RUN_RECORD = ("summary.json", "config.yml", "train_log.csv")
RESULTS_MD = REPO / "RESULTS.md"
RUNS = REPO / "results" / "runs"
SHIPPED = REPO / "python" / "propfail" / "policies" / "shipped"
#: What a shipped policy folder must not hold (its log lives in results/runs/<run>/, a retired
#: policy in results/ablations/).
SHIPPED_LEFTOVERS = ("archive", "train_log.csv")
#: Where the scripts live that may read data files (they must read them inside the repository).
SCRIPT_ROOTS = ("training/", "benchmarks/", "python/")
# Built from pieces so that this file does not match itself.
OUTSIDE_DATA = re.compile("|".join([r"\.\./" + "shared", "shared" + "/data", r"[\"']" + "shared" + r"[\"']\s*/"]))


def _tracked() -> list[str]:
    if shutil.which("git") is None or not (REPO / ".git").exists():
        pytest.skip("not a git checkout")
    out = subprocess.run(["git", "ls-files", "-z"], cwd=REPO, capture_output=True, check=False)
    if out.returncode != 0:
        pytest.skip("git ls-files failed")
    return [p for p in out.stdout.decode().split("\0") if p]


def _text(path: Path) -> str | None:
    if path.suffix.lower() in BINARY_SUFFIXES or not path.is_file():
        return None
    data = path.read_bytes()
    if b"\0" in data[:8192]:
        return None
    return data.decode("utf-8", errors="replace")


def _tracked_texts() -> dict[str, str]:
    texts = {}
    for p in _tracked():
        t = _text(REPO / p)
        if t is not None:
            texts[p] = t
    return texts


def absolute_paths(texts: dict[str, str]) -> list[str]:
    """`path:line: text` of every absolute machine path in the given files."""
    hits = []
    for p, t in texts.items():
        for i, line in enumerate(t.splitlines(), 1):
            if ABSOLUTE_PATH.search(line):
                hits.append(f"{p}:{i}: {line.strip()[:160]}")
    return hits


def _expand(name: str) -> list[str]:
    """Brace alternatives `a{b,c}d` -> [abd, acd] (one level, as RESULTS.md writes them)."""
    m = re.search(r"\{([^{}]*)\}", name)
    if not m:
        return [name]
    return [x for alt in m.group(1).split(",") for x in _expand(name[: m.start()] + alt + name[m.end():])]


def cited_runs(text: str) -> set[str]:
    """Run folder names cited as `runs/<name>` or `results/runs/<name>` (globs and braces kept)."""
    names = set()
    for m in re.finditer(r"(?<![\w.-])(?:results/)?runs/([A-Za-z0-9_.\-*{},]+)", text):
        name = m.group(1).rstrip(".,")
        if name:
            names.add(name)
    return names


def missing_run_records(names: set[str], root: Path) -> list[str]:
    problems = []
    for cited in sorted(names):
        for name in _expand(cited):
            runs = sorted(glob.glob(str(root / name))) if "*" in name else [str(root / name)]
            if not runs:
                problems.append(f"{cited}: nothing matches under {root.relative_to(REPO)}")
            for run in runs:
                missing = [f for f in RUN_RECORD if not (Path(run) / f).is_file()]
                if missing:
                    problems.append(f"{cited}: {Path(run).relative_to(REPO)} lacks {', '.join(missing)}")
    return problems


def leftovers_in_shipped(root: Path) -> list[str]:
    """`archive` folders and `train_log.csv` files under the shipped policies' root."""
    return sorted(str(p.relative_to(root)) for p in root.rglob("*") if p.name in SHIPPED_LEFTOVERS)


def outside_data_refs(texts: dict[str, str]) -> list[str]:
    """`path:line: text` of every script line under `SCRIPT_ROOTS` that reaches outside the
    repository for data (`../shared/...`, `shared/data`, a path built from a "shared" folder)."""
    hits = []
    for p, t in texts.items():
        if not p.startswith(SCRIPT_ROOTS):
            continue
        for i, line in enumerate(t.splitlines(), 1):
            if OUTSIDE_DATA.search(line):
                hits.append(f"{p}:{i}: {line.strip()[:160]}")
    return hits


def _mentions(text: str, runs: list[str]) -> set[str]:
    """The run folders of `runs` that `text` names, by name or by a cited glob or brace pattern
    (`results/runs/pilot3*`, `runs/x{03,10}`)."""
    found = {r for r in runs if re.search(r"(?<![\w-])" + re.escape(r) + r"(?!\w)", text)}
    for cited in cited_runs(text):
        for name in _expand(cited):
            found |= {r for r in runs if fnmatch.fnmatchcase(r, name)}
    return found


def unreferenced_runs(texts: dict[str, str], records: dict[str, str]) -> list[str]:
    """Run folders (the keys of `records`, each with the text of its own files) that nothing
    refers to. A run is referenced by a file outside results/runs/ (a document, code, a shipped
    policy's record) or by the record of a referenced run (a continuation keeps the run it
    continued from); a run's own record does not count."""
    runs = sorted(records)
    keep: set[str] = set()
    for p, t in texts.items():
        if not p.startswith("results/runs/"):
            keep |= _mentions(t, runs)
    todo = sorted(keep)
    while todo:
        run = todo.pop()
        for parent in _mentions(records[run], runs) - keep - {run}:
            keep.add(parent)
            todo.append(parent)
    return [r for r in runs if r not in keep]


def _run_records() -> dict[str, str]:
    """Each folder of results/runs/ and the text of its files."""
    return {run.name: "\n".join(t for f in sorted(run.iterdir()) if (t := _text(f)) is not None)
            for run in sorted(RUNS.iterdir()) if run.is_dir()}


DOC_REF = re.compile(r"(?<![\w.-])((?:\.\./|[\w.-]+/)*)docs/([\w.-]+(?:/[\w.-]+)*\.(?:md|rst|txt))")
MD_LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")


def missing_docs(texts: dict[str, str]) -> list[str]:
    """`docs/...` files cited anywhere that do not exist in the repository (or lie outside it)."""
    problems = []
    for p, t in texts.items():
        for m in DOC_REF.finditer(t):
            prefix, name = m.group(1), m.group(2)
            if ".." in prefix:
                problems.append(f"{p}: cites {m.group(0)}, outside the repository")
            elif not ((REPO / prefix / "docs" / name).is_file() or (REPO / "docs" / name).is_file()):
                problems.append(f"{p}: cites {m.group(0)}, which does not exist")
    return problems


def broken_markdown_links(texts: dict[str, str]) -> list[str]:
    """Relative links and images of tracked Markdown files that do not resolve."""
    problems = []
    for p, t in texts.items():
        if not p.endswith(".md"):
            continue
        for m in MD_LINK.finditer(t):
            target = m.group(1).split("#", 1)[0]
            if not target or re.match(r"^[a-z][a-z0-9+.-]*:", target):
                continue
            if not ((REPO / p).parent / target).exists():
                problems.append(f"{p}: link to {m.group(1)}, which does not exist")
    return problems


def test_no_absolute_machine_paths_in_tracked_files():
    hits = absolute_paths(_tracked_texts())
    assert not hits, "absolute machine paths (write them relative to the repository root):\n" + "\n".join(hits)


def test_runs_folder_is_not_tracked():
    tracked = [p for p in _tracked() if p.startswith("runs/")]
    assert not tracked, f"{len(tracked)} files under runs/ are tracked (the lab notebook stays out of git), e.g. {tracked[:3]}"


def test_every_cited_run_has_its_record():
    names = cited_runs(RESULTS_MD.read_text())
    assert names, "RESULTS.md cites no runs: the pattern is broken"
    for cmd in sorted(REPO.glob("python/propfail/policies/shipped/**/command.txt")):
        names |= {m.group(1) for m in re.finditer(r"--out\s+(?:results/)?runs/(\S+)", cmd.read_text())}
    problems = missing_run_records(names, REPO / "results" / "runs")
    assert not problems, "cited runs without their record in results/runs/:\n" + "\n".join(problems)


def test_cited_docs_exist():
    problems = missing_docs(_tracked_texts())
    assert not problems, "\n".join(problems)


def test_markdown_links_resolve():
    problems = broken_markdown_links(_tracked_texts())
    assert not problems, "\n".join(problems)


def test_every_figure_is_cited_with_its_command():
    results = RESULTS_MD.read_text()
    for fig in sorted((REPO / "figures").glob("*.png")):
        rel = f"figures/{fig.name}"
        assert re.search(rf"--out {re.escape(rel)}", results), f"RESULTS.md gives no command writing {rel}"


def test_curve_figures_regenerate_from_the_run_records(tmp_path):
    """Each `plot_curves.py` command RESULTS.md gives runs on results/runs/ alone and draws a
    figure of the committed figure's size."""
    pytest.importorskip("matplotlib")
    from PIL import Image

    cmds = re.findall(r"python (training/plot_curves\.py [^`\n]*?) --out (figures/\S+\.png)", RESULTS_MD.read_text())
    assert {fig for _, fig in cmds} >= {f"figures/{p.name}" for p in (REPO / "figures").glob("*.png") if not p.name.startswith("fig3")}
    for args, fig in cmds:
        runs = args.split()[1:]
        assert all(r.startswith("results/runs/") for r in runs), f"{fig} is drawn from {runs}, not results/runs/"
        out = tmp_path / Path(fig).name
        subprocess.run([sys.executable, "training/plot_curves.py", *runs, "--out", str(out)], cwd=REPO, check=True,
                       capture_output=True)
        assert Image.open(out).size == Image.open(REPO / fig).size


def test_shipped_policies_hold_no_logs_or_retired_policies():
    """The wheel carries `python/propfail/policies/shipped/` whole: no training log (it stays in
    results/runs/<run>/) and no `archive/` (a retired policy is kept in results/ablations/)."""
    found = leftovers_in_shipped(SHIPPED)
    assert not found, f"under {SHIPPED.relative_to(REPO)}: " + ", ".join(found)


def test_scripts_read_data_inside_the_repository():
    hits = outside_data_refs(_tracked_texts())
    assert not hits, "scripts reading data outside the repository (commit it to data/):\n" + "\n".join(hits)


def test_every_data_file_has_its_provenance():
    readme = (REPO / "data" / "README.md").read_text()
    files = [p.name for p in sorted((REPO / "data").iterdir()) if p.is_file() and p.name != "README.md"]
    assert files, "data/ holds no data file"
    missing = [f for f in files if f"`{f}`" not in readme]
    assert not missing, f"data/README.md does not describe {missing}"


def test_every_run_record_is_referenced():
    """Each folder of results/runs/ is cited by a document, code or a shipped policy's record, or
    is the run a cited run continued from; the others are leftovers to delete (`git rm -r`)."""
    records = _run_records()
    assert records, "results/runs/ is empty"
    unused = unreferenced_runs(_tracked_texts(), records)
    assert not unused, f"{len(unused)} run folders in results/runs/ that nothing refers to:\n" + "\n".join(unused)


def test_the_checks_catch_violations(tmp_path):
    """The helpers flag what they should (so a passing suite means something)."""
    bad_path = "/".join(["", "root", "x", "bin", "python"])
    assert absolute_paths({"f.txt": f"ok\n{bad_path} train.py\n"}) == [f"f.txt:2: {bad_path} train.py"]
    assert absolute_paths({"f.txt": "training/hyperparams.yml https://example.org/home/x ~/tmp/y"}) == []
    assert cited_runs("see `runs/a__b`, `results/runs/c{1,2}` and results/runs/<run>/.") == {"a__b", "c{1,2}"}
    assert _expand("x{03,10}") == ["x03", "x10"]
    assert missing_run_records({"no_such_run_here"}, REPO / "results" / "runs")
    outside = "../" + "shared/docs/" + "paper-" + "notes.md"
    assert missing_docs({"f.md": f"see `{outside}`"})
    assert missing_docs({"f.md": "see " + "docs/" + "no-such-document.md"})
    assert not missing_docs({"f.md": "see docs/errata.md and docs/conventions.md"})
    assert broken_markdown_links({"README.md": "[x](no/such/file.md) [y](RESULTS.md) [z](https://x.org)"}) == [
        "README.md: link to no/such/file.md, which does not exist"]
    (tmp_path / "A-v0" / "archive" / "B-v0").mkdir(parents=True)
    (tmp_path / "A-v0" / "model.zip").write_bytes(b"")
    (tmp_path / "C-v0").mkdir()
    (tmp_path / "C-v0" / "train_log.csv").write_text("round\n")
    assert leftovers_in_shipped(tmp_path) == ["A-v0/archive", "C-v0/train_log.csv"]
    outside = ".." + "/shared/data/x.npz"
    built = 'REPO.parent / "' + 'shared" / "data" / "x.npz"'
    assert outside_data_refs({"training/a.py": f"f = '{outside}'", "python/b.py": built,
                              "tests/c.py": outside, "training/d.py": 'DATA = REPO / "data" / "x.npz"'}) == [
        f"training/a.py:1: f = '{outside}'", f"python/b.py:1: {built}"]
    records = {"a__0": "", "a__0__cont": "--trained-agent runs/a__0", "b__0": "", "b__0__x": "", "c_03": "",
               "c_10": "", "d": "", "d2": "--trained-agent runs/d", "p3": "", "p3b": ""}
    texts = {"RESULTS.md": "`results/runs/a__0__cont`, `results/runs/c_{03,10}` and `results/runs/p3*`",
             "results/runs/b__0/command.txt": "--out runs/b__0 runs/b__0__x", "x.yml": "runs/d2"}
    assert unreferenced_runs(texts, records) == ["b__0", "b__0__x"]
