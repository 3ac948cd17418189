"""Every bundled benchmark loads with the counts of the benchmarks' README table."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from dmfb.io import bundled_names, bundled_resource, load_problem

pytestmark = pytest.mark.filterwarnings("ignore::dmfb.formats.FormatWarning")

# The table in ../shared/benchmarks/dmfb/README.md (copied, so the test runs anywhere):
# bench: (grid, subproblems, nets, max nets per subproblem, 3-pin nets, timing constraint)
ASSAYS = {
    "in-vitro_1": ("16x16", 11, 28, 5, 6, 20),
    "in-vitro_2": ("14x14", 15, 35, 6, 6, 20),
    "protein_1": ("21x21", 64, 181, 6, 8, 20),
    "protein_2": ("13x13", 78, 178, 6, 8, 20),
}
SHARED_README = Path(__file__).resolve().parents[2] / "shared" / "benchmarks" / "dmfb" / "README.md"


def _counts(problem):
    nets = [len(s.nets) for s in problem.subproblems]
    three = sum(n.is_three_pin for s in problem.subproblems for n in s.nets)
    return (f"{problem.width}x{problem.height}", len(problem.subproblems), sum(nets), max(nets),
            three, problem.timing_constraint)


@pytest.mark.skipif(not SHARED_README.exists(), reason="shared benchmark README not present")
def test_copied_table_matches_the_shared_readme():
    rows = {}
    for line in SHARED_README.read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 7 and cells[0] in ASSAYS:
            rows[cells[0]] = (cells[1], *map(int, cells[2:]))
    assert rows == ASSAYS


@pytest.mark.parametrize("name", sorted(ASSAYS))
def test_assays_load_with_the_readme_counts(name):
    assert _counts(load_problem(name)) == ASSAYS[name]


def _raw_net_lines(name: str) -> int:
    """Net count straight from the file text, independent of the reader."""
    text = bundled_resource(name).read_text("utf-8")
    return sum(1 for ln in text.splitlines() if ln.split()[:1] == ["net"])


SUITES = [n for n in bundled_names() if n.startswith(("suite1/", "suite2/"))]


def test_forty_suite_files_and_all_names():
    assert len([n for n in SUITES if n.startswith("suite1/")]) == 30
    assert len([n for n in SUITES if n.startswith("suite2/")]) == 10
    assert bundled_names()[:4] == ["in-vitro_1", "in-vitro_2", "protein_1", "protein_2"]
    assert bundled_names()[-2:] == ["examples/entropy_fig1", "examples/high_performance_fig5"]
    assert len(bundled_names()) == 46


@pytest.mark.parametrize("name", SUITES)
def test_suite_files_load(name):
    p = load_problem(name)
    (sub,) = p.subproblems
    width = int(re.search(r"test_(\d+)_", name).group(1)) if "suite1" in name else p.width
    assert p.name == name and sub.index == 1
    assert not any(n.is_three_pin for n in sub.nets)
    assert len(sub.nets) == _raw_net_lines(name)
    if name.startswith("suite1/"):
        # README: 12x12 to 48x48 with as many nets as the grid is wide
        assert p.width == p.height == width == len(sub.nets)
    else:
        # README: 13x13 to 48x48, 5 to 20 nets, heavy blockage
        assert 13 <= p.width == p.height <= 48 and 5 <= len(sub.nets) <= 20 and sub.blocks


def test_suite_counts_summary():
    # one statement of the whole table: 40 files, Suite I nets = width, Suite II 5..20 nets
    nets = {n: len(load_problem(n).subproblems[0].nets) for n in SUITES}
    assert sum(v for k, v in nets.items() if k.startswith("suite1/")) == (
        4 * 12 + 6 * 16 + 6 * 24 + 6 * 32 + 8 * 48)
    assert sorted(v for k, v in nets.items() if k.startswith("suite2/")) == [
        5, 6, 6, 7, 8, 9, 10, 12, 12, 20]


def test_examples_load():
    for name in ("examples/entropy_fig1", "examples/high_performance_fig5"):
        p = load_problem(name)
        assert len(p.subproblems) == 1 and len(p.subproblems[0].nets) == 6


def test_aliases_and_sources():
    assert load_problem("assays/protein_2") == load_problem("protein_2")
    assert load_problem("suite1/test_12_12_1.in").name == "suite1/test_12_12_1"
    assert load_problem("in-vitro_2").source == "bundled:in-vitro_2"
