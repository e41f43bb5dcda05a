#!/bin/sh
# The whole test suite, as the README's quick start spells it: make a virtual environment,
# install the project with its test tools, lint, format-check, type-check and test.
set -eu
cd "$(dirname "$0")/.."
python3 -m venv .venv
.venv/bin/python -m pip install --quiet --upgrade pip
.venv/bin/python -m pip install --quiet -e '.[test]'
.venv/bin/ruff check .
.venv/bin/ruff format --check .
.venv/bin/mypy
# pytest exits with 5 when it collects nothing: that is a failure here too (set -e).
.venv/bin/pytest
