"""The reference pages list every option with its default and stay reference-sized."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from pydantic import BaseModel

from ipf_env.core.plant_config import PlantConfig
from ipf_env.core.randomization import RandomizeConfig
from ipf_env.core.tracking_config import TrackingConfig, WBCConfig
from ipf_env.envs.config import PushEnvConfig

DOCS = Path(__file__).resolve().parents[1] / "docs"


def table_rows(page: str) -> dict[str, list[str]]:
    """Markdown table rows of a page by the names in their first cell (``a``, ``b`` in "`a`, `b`")."""
    rows = {}
    for line in (DOCS / page).read_text().splitlines():
        if line.startswith("| `"):
            cells = [c.strip() for c in line.strip("|").split(" | ")]
            for name in re.findall(r"`([A-Za-z_.]+)`", cells[0]):
                rows[name.split(".")[-1]] = cells
    return rows


@pytest.mark.parametrize("model,page", [
    (PushEnvConfig, "envs.md"), (PlantConfig, "envs.md"), (TrackingConfig, "coman.md"), (WBCConfig, "coman.md"),
    (RandomizeConfig, "versatile.md"),
])
def test_every_option_is_in_a_table_with_its_default(model: type[BaseModel], page: str):
    rows = table_rows(page)
    for name, field in model.model_fields.items():
        assert name in rows, f"{model.__name__}.{name} is not in a table of docs/{page}"
        default = field.get_default(call_default_factory=True)
        row = " ".join(rows[name][1:])
        if isinstance(default, bool):
            assert str(default) in row, f"{name}: default {default!r} not in its row {rows[name]}"
        elif isinstance(default, (int, float)):
            numbers = {float(x) for x in re.findall(r"-?\d+(?:\.\d+)?(?:e-?\d+)?", row)}
            assert float(default) in numbers, f"{name}: default {default!r} not in its row {rows[name]}"


def test_pages_are_reference_sized():
    for page in DOCS.glob("*.md"):
        assert page.stat().st_size <= 12_500, f"{page.name}: {page.stat().st_size} bytes (a reference page: <= ~12 KB)"
    readme = DOCS.parent / "README.md"
    assert readme.stat().st_size <= 6_500, f"README.md: {readme.stat().st_size} bytes (a front page: <= ~6 KB)"


def test_the_reports_have_an_index_of_every_report():
    index = (DOCS / "reports" / "README.md").read_text()
    for report in (DOCS / "reports").glob("*.md"):
        if report.name != "README.md":
            assert f"({report.name})" in index, f"{report.name} is not in docs/reports/README.md"


def test_every_relative_link_resolves():
    root = DOCS.parent
    pages = [root / "README.md", root / "CHANGELOG.md", *DOCS.glob("*.md"), *(DOCS / "reports").glob("*.md")]
    broken = []
    for page in pages:
        for target in re.findall(r"\]\(([^)\s]+)\)", page.read_text()):
            if re.match(r"[a-z]+:", target) or target.startswith("#"):
                continue
            path = (page.parent / target.split("#")[0]).resolve()
            if not path.exists():
                broken.append(f"{page.relative_to(root)} -> {target}")
    assert not broken, "links to nothing: " + "; ".join(broken)
