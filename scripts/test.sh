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
# One worker per core (pytest-xdist), each test module on one worker (--dist loadscope: a
# module's fixtures are built once). numba's on-disk cache is safe for workers compiling the
# same kernels at once: it writes each file to a unique temporary name and renames it into place.
.venv/bin/pytest -n auto --dist loadscope
