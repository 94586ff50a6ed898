"""What a user sees of the package itself: --version, the licence, how to cite it."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

from hoisttwin.cli import main
from hoisttwin.version import __version__

ROOT = Path(__file__).resolve().parents[1]


def test_version_prints_and_exits_0(capsys):
    try:
        code = main(["--version"])
    except SystemExit as exc:  # argparse exits; the CLI's boundary may return the code
        code = exc.code
    assert code == 0
    out, err = capsys.readouterr()
    assert out.strip() == f"hoisttwin {__version__}" and err == ""


def test_version_from_the_console_entry():
    done = subprocess.run([sys.executable, "-m", "hoisttwin", "--version"],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == f"hoisttwin {__version__}"


def test_licence_is_mit_as_pyproject_says():
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    assert meta["license"] == "MIT"  # an SPDX expression (setuptools ≥ 77), not a table
    text = (ROOT / "LICENSE").read_text(encoding="utf-8")
    assert text.startswith("MIT License")
    assert "hoisttwin contributors" in text
    assert meta["license-files"] == ["LICENSE"]


def test_citation_names_this_version_and_the_thesis():
    text = (ROOT / "CITATION.cff").read_text(encoding="utf-8")
    fields = dict(line.split(": ", 1) for line in text.splitlines()
                  if line and not line.startswith((" ", "#", "-")) and ": " in line)
    assert fields["cff-version"] == "1.2.0"
    assert fields["version"].strip('"') == __version__  # one version: hoisttwin/version.py
    assert fields["license"] == "MIT"
    assert "Sokka" in text and "2018" in text


def test_scenario_files_are_package_data_of_their_own_package():
    """setuptools warned that hoisttwin.data.scenarios was data without a package."""
    tool = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]
    setup = tool["setuptools"]
    assert "hoisttwin.data.scenarios" in setup["packages"]
    assert setup["package-data"]["hoisttwin.data.scenarios"] == ["*.toml"]
    shipped = ROOT / "src" / "hoisttwin" / "data" / "scenarios"
    assert sorted(shipped.glob("*.toml"))
