"""The README's case-file reference is the schema's own rendering (no drift)."""

from pathlib import Path

from taichi_sph.schema import markdown

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_schema_matches_code():
    text = README.read_text()
    assert markdown().strip() in text, "README schema is stale: paste the output of `taichi-sph schema`"


def test_readme_test_command_is_what_ci_runs():
    ci = (README.parent / ".ci" / "run").read_text()
    assert "python3 -m pytest -q" in README.read_text()
    assert ci.strip().splitlines()[-1] == "python3 -m pytest -q"



def test_package_version_is_pyprojects():
    import re

    from taichi_sph import __version__

    text = (README.parent / "pyproject.toml").read_text()
    assert re.search(r'^version = "([^"]+)"', text, re.M).group(1) == __version__
