"""README.md's "which to pick" table is recipe_1e5's committed summary.md, cell for cell, and the README stays short."""

from __future__ import annotations

import math
import re
import statistics
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SUMMARY = ROOT / "benchmarks" / "results" / "recipe_1e5" / "summary.md"
# README column -> recipe_1e5 label
COLUMNS = {"TD2GN": "Chosen", "SB3 TD3": "TD3", "SB3 SAC": "SAC", "sb3-contrib CrossQ": "CrossQ"}


def _final_scores(lines: list[str]) -> dict[tuple[str, str], str]:
    """(label, environment) -> the final-score cell of summary.md's IQM table."""
    header = next(i for i, line in enumerate(lines) if line.startswith("| environment |"))
    labels = [cell.strip() for cell in lines[header].strip("|").split("|")][1:]
    cells = {}
    for line in lines[header + 2 :]:
        if not line.startswith("| ") or line.startswith("| normalized"):
            break
        env, *values = (cell.strip().strip("*") for cell in line.strip("|").split("|"))
        cells.update({(label, env): value for label, value in zip(labels, values, strict=True)})
    return cells


def _rounded(cell: str) -> str:
    """``5521.62 [5178.05, 5714.09]`` -> ``5522 [5178, 5714]`` (halves rounded up)."""
    point, low, high = (math.floor(float(number) + 0.5) for number in re.findall(r"-?[\d.]+", cell))
    return f"{point} [{low}, {high}]"


def expected_rows() -> list[str]:
    lines = SUMMARY.read_text().splitlines()
    scores = _final_scores(lines)
    envs = list(dict.fromkeys(env for _, env in scores))
    rows = [f"| {env} | " + " | ".join(_rounded(scores[(label, env)]) for label in COLUMNS.values()) + " |" for env in envs]
    hours: dict[str, list[float]] = {}
    for line in lines:  # the runs table: | label | environment | seed | final score | wall-clock | ...
        match = re.match(r"\| ([^|]+) \| [^|]+ \| \d+ \| [^|]+ \| ([\d.]+) h", line)
        if match:
            hours.setdefault(match[1], []).append(float(match[2]))
    cost = " | ".join(f"{statistics.median(hours[label]):.1f}" for label in COLUMNS.values())
    return [*rows, f"| hours per run | {cost} |"]


def test_the_readme_table_is_the_committed_summary():
    readme = (ROOT / "README.md").read_text().splitlines()
    header = readme.index("| environment | " + " | ".join(COLUMNS) + " |")
    assert readme[header + 2 : header + 2 + len(expected_rows())] == expected_rows()


def test_the_readme_is_short_and_its_links_exist():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 80
    for target in re.findall(r"\]\(([^)#]+)\)", text):
        assert (ROOT / target).exists(), target
