#!/bin/sh
# The whole test suite, as the README's quick start spells it: make a virtual environment,
# install the project with its test and dev tools (extras test, dev), lint, format-check, type-check, check the import
# layers and test.
set -eu
cd "$(dirname "$0")/.."
python3 -m venv .venv
.venv/bin/python -m pip install --quiet --upgrade pip
.venv/bin/python -m pip install --quiet -e '.[test,dev]'
.venv/bin/ruff check .
.venv/bin/ruff format --check .
.venv/bin/mypy
# The import layers of docs/architecture.md (pyproject.toml, [tool.importlinter]).
.venv/bin/lint-imports --no-cache
# pytest exits with 5 when it collects nothing: that is a failure here too (set -e).
.venv/bin/pytest
