"""docs/physics.md: every citation of it names a section that exists, nothing cites a
document outside the repository, and the numbers the page quotes are what the code gives."""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from maskgen.disk import closed_forms as cf
from maskgen.material import Material

ROOT = Path(__file__).resolve().parents[1]
PHYSICS = ROOT / "docs" / "physics.md"
#: Documents that live outside the repository (a user's checkout does not have them).
OUTSIDE = re.compile(r"PHYSICS\.md|\.\./shared|RELAXER-NOTES\.md|DEVICES\.md|ARCHITECTURE\.md|STYLE\.md")
SECTION = re.compile(r"§(\d+(?:\.\d+)?)(?:\s*[-–]\s*(\d+(?:\.\d+)?))?")


def _sources() -> list[Path]:
    files = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    for folder, pattern in (("maskgen", "*.py"), ("tests", "*.py"), ("templates", "*.toml"),
                            ("bench", "*.py")):
        files += sorted((ROOT / folder).rglob(pattern))
    return [f for f in files if f.resolve() != Path(__file__).resolve()]


def _sections() -> set[str]:
    heads = re.findall(r"^#{2,3} (\d+(?:\.\d+)?)[. ]", PHYSICS.read_text(encoding="utf-8"), re.M)
    return set(heads)


def test_every_cited_section_exists():
    sections = _sections()
    assert {"1", "2.1", "3.1", "4.4", "5.3", "6", "7", "8"} <= sections
    wrong = []
    for path in _sources():
        text = path.read_text(encoding="utf-8")
        if "docs/physics.md" not in text and path != PHYSICS:
            continue
        for first, last in SECTION.findall(text):
            for number in filter(None, (first, last)):
                if number not in sections:
                    wrong.append(f"{path.relative_to(ROOT)}: §{number}")
    assert not wrong, f"citations of docs/physics.md sections that do not exist: {wrong}"


def test_nothing_cites_documents_outside_the_repository():
    found = [f"{path.relative_to(ROOT)}:{n}: {line.strip()}"
             for path in _sources()
             for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
             if OUTSIDE.search(line)]
    assert not found, ("cite docs/physics.md §N (or docs/devices.md, docs/dose.md) instead of "
                       f"documents a checkout does not have: {found}")


def test_quoted_angles_match_the_code():
    m = Material(0.8, 0.5)
    assert m.theta_deg == pytest.approx(50.194, abs=5e-4)
    assert m.gamma == pytest.approx(1.2, rel=1e-12)
    assert math.degrees(m.cone_deficit_rad) == pytest.approx(35.994, abs=5e-4)
    assert Material(1.0, 0.5).theta_deg == pytest.approx(54.7356, abs=5e-5)
    assert Material(0.8, 0.0).theta_deg == 90.0


def test_printed_cone_and_anticone_formulas_give_the_quoted_wrong_values():
    m = Material(0.8, 0.5)
    g, ratio = m.gamma, m.lam_perp / m.lam_par
    printed_cone = 2 * (math.atan(ratio / g) - math.atan(1 / g))
    printed_anticone = 2 * (math.atan(g * ratio) - math.atan(g))
    assert math.degrees(printed_cone) == pytest.approx(19.09, abs=5e-3)
    assert printed_anticone == pytest.approx(m.cone_deficit_rad / 2, rel=1e-12)


def test_truncated_cone_lambda_decreases_outwards_from_one():
    rho = np.linspace(0.0, 3.0, 31)
    lam = (0.5 + 0.5 * rho) / cf.truncated_cone_R(rho, 0.5, 0.5)
    assert lam[0] == pytest.approx(1.0, abs=1e-15)
    assert np.all(np.diff(lam) < 0)
    assert lam[10] == pytest.approx(0.717, abs=5e-4)
