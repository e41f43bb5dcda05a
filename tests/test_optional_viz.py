"""The core install works without the ``viz`` extra (matplotlib, meshcat): a headless user
can simulate, estimate and import, and the commands that draw say what to install.

Run in a subprocess whose import system hides the viz packages, as on a machine where they
were never installed (``pip install .`` without ``[viz]``).
"""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

HIDE = textwrap.dedent(
    """
    import importlib.abc, importlib.util, sys
    HIDDEN = ("matplotlib", "meshcat", "zmq", "umsgpack")
    class Hide(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if name.split(".")[0] in HIDDEN:
                raise ModuleNotFoundError(f"No module named {name!r}")
    sys.meta_path.insert(0, Hide())
    _find = importlib.util.find_spec
    def find(name, *a, **k):
        return None if name.split(".")[0] in HIDDEN else _find(name, *a, **k)
    importlib.util.find_spec = find
    """
)


def _run(code: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", HIDE + textwrap.dedent(code)],
        cwd=cwd, capture_output=True, text=True, timeout=600,
    )  # fmt: skip


def test_every_module_but_the_drawing_ones_imports_without_viz(tmp_path):
    done = _run(
        """
        import importlib, pkgutil, sea_multilink
        skip = ("sea_multilink.viz.", "sea_multilink._bundled")
        drawing = ("sea_multilink.experiments.main_job", "sea_multilink.__main__")
        for m in pkgutil.walk_packages(sea_multilink.__path__, "sea_multilink."):
            if not m.name.startswith(skip) and m.name not in drawing:
                importlib.import_module(m.name)
        try:  # the hiding works
            import matplotlib  # noqa: F401
        except ModuleNotFoundError:
            print("imported everything; matplotlib hidden")
        """,
        tmp_path,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert "imported everything; matplotlib hidden" in done.stdout


def test_commands_without_viz_simulate_estimate_and_name_the_extra(tmp_path):
    done = _run(
        """
        from sea_multilink.cli import main
        args = ["--scenario", "excitation", "--duration", "0.3", "--quiet"]
        assert main(["simulate", "paper_rig", *args, "--out", "log.csv"]) == 0
        assert main(["estimate", "paper_rig", "log.csv", "--out", "est.csv", "--quiet"]) == 0
        assert main(["view", "paper_rig", "log.csv", "--save", "v.html"]) == 2
        assert main(["run", "--quiet"]) == 2
        """,
        tmp_path,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert "sea-multilink view needs the plotting and viewing packages" in done.stderr
    assert "sea-multilink run (its figures and report) needs" in done.stderr
    assert done.stderr.count("pip install 'sea-multilink[viz]'") == 2
    assert (tmp_path / "est.csv").is_file() and not (tmp_path / "v.html").exists()
    assert not (tmp_path / "runs").exists()
