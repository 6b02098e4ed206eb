"""The project ships its licence: a LICENSE file at the root, declared for the built package."""

from __future__ import annotations

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_license_file_is_bsd3_and_declared():
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("BSD 3-Clause License")
    assert "Copyright (c) 2026, the l1track authors" in text
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert project["license"] == "BSD-3-Clause"
    assert project["license-files"] == ["LICENSE"]  # setuptools >= 77 puts it in the wheel


def test_copied_data_keeps_its_licences():
    data = ROOT / "tests" / "data"
    assert "Redistribution" in (data / "px4-ulog" / "LICENSE.md").read_text()
    assert "Redistribution" in (data / "eth-data-driven-dynamics" / "LICENSE").read_text()
    assert "commit" in (data / "README.md").read_text()
