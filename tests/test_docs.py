"""The documentation site as built (``make docs`` runs before the tests in ``make test``).

It works offline: no page loads a script, style sheet, font or image from elsewhere.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

SITE = Path(__file__).resolve().parents[1] / "docs" / "_build" / "html"
REMOTE = re.compile(r"<(?:script|link|img|iframe|source)\b[^>]*\b(?:src|href)=[\"']"
                    r"(?:https?:)?//", re.I)


@pytest.fixture(scope="module")
def pages() -> list[Path]:
    if not (SITE / "index.html").exists():
        pytest.skip("the docs are not built (make docs)")
    return sorted(SITE.rglob("*.html"))


def test_no_page_loads_anything_from_the_network(pages):
    offenders = [str(p.relative_to(SITE)) for p in pages
                 if REMOTE.search(p.read_text(encoding="utf-8"))]
    assert offenders == []


def test_the_site_has_its_parts(pages):
    names = {str(p.relative_to(SITE)) for p in pages}
    for page in ("index.html", "getting-started.html", "validation.html", "api.html",
                 "guide/cli.html", "models/robi.html", "auto_examples/index.html",
                 "generated/robi.simulation.html"):
        assert page in names, page
    gallery = [p for p in names if re.match(r"auto_examples/plot_\d+", p)]
    assert len(gallery) >= 5
    images = list((SITE / "_images").glob("sphx_glr_plot_*.png"))
    assert len(images) >= 5  # every example drew its figure at this build
    validation = (SITE / "auto_examples" / "plot_05_validation.html").read_text(encoding="utf-8")
    assert "against Pinocchio" in validation and "max relative drift" in validation


def test_the_cli_page_has_every_command(pages):
    import typer

    from robi.interfaces.cli.app import app

    page = (SITE / "guide" / "cli.html").read_text(encoding="utf-8")
    names = list(typer.main.get_command(app).commands)  # every group's, merged
    assert len(names) >= 15
    for name in names:
        assert f"robi {name}" in page, name
