# pre-commit hooks (https://pre-commit.com): `pre-commit install` once, then every commit runs
# ruff's check and format on its staged files with pyproject.toml's rules. `rev` must equal the ruff pin in
# requirements/tools.txt, which `python3 scripts/dev.py lint` (and CI) uses.
repos:
  - repo: https://github.com/astral-sh/ruff-pre-commit
    rev: v0.17.5
    hooks:
      - id: ruff-check
      - id: ruff-format
