# ruff before each commit: `pip install pre-commit && pre-commit install` (once per clone).
# CI (.ci/run) runs the same `ruff check .`; the rev is the test extra's pinned ruff
# (pyproject.toml), and tests/test_readme.py holds the two equal.
repos:
  - repo: https://github.com/astral-sh/ruff-pre-commit
    rev: v0.17.8
    hooks:
      - id: ruff-check
