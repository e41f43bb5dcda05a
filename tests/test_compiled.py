"""numba's cache directory: outside the package, one per version of the kernels' sources."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

from sea_multilink import compiled


def test_digest_follows_the_kernel_sources_only(tmp_path: Path) -> None:
    """A change in any module with a kernel (a callee in another module included) gives a
    new cache directory; a change elsewhere does not."""
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "a.py").write_text("@njit(cache=True)\ndef f(x):\n    return x\n")
    (pkg / "sub" / "b.py").write_text("@njit(cache=True)\ndef g(x):\n    return f(x)\n")
    (pkg / "cli.py").write_text("print('no kernel here')\n")
    first = compiled.kernel_sources_digest(pkg)
    (pkg / "cli.py").write_text("print('still none')\n")
    assert compiled.kernel_sources_digest(pkg) == first
    (pkg / "a.py").write_text("@njit(cache=True)\ndef f(x):\n    return 2 * x\n")
    changed = compiled.kernel_sources_digest(pkg)
    assert changed != first and len(changed) == 12


def test_cache_dir_is_the_packages_digest_and_children_share_it() -> None:
    assert compiled.CACHE_DIR.name == compiled.kernel_sources_digest()
    assert compiled.PACKAGE_DIR not in compiled.CACHE_DIR.parents
    env = {**os.environ, "NUMBA_CACHE_DIR": str(compiled.CACHE_DIR)}  # as a child inherits it
    code = "import sea_multilink.compiled as c; print(c.CACHE_DIR)"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert Path(out.stdout.strip()) == compiled.CACHE_DIR


def _kernel_module(path: Path, name: str):  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_kernels_cached_says_whether_numba_will_load_this_files_kernels(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """After a reinstall `run` compiled for 9 s (its µs per tick 8980 against 234 warm) with no
    notice: kernels_cached looked for any cache file of the module's stem, and another
    install's (one cache subdirectory per install path, the same digest) counted. Now: cached
    only when numba would load this very file's kernels (its index for this path, for these
    contents). (A tiny kernel module, its cache in tmp_path.)"""
    import numba.core.config

    # (numba rereads its config from the environment when it compiles: both)
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(numba.core.config, "CACHE_DIR", str(tmp_path / "cache"))
    src = "from numba import njit\n\n\n@njit(cache=True)\ndef kernel(x):\n    return x + 1\n"
    a = tmp_path / "install_a" / "kernels.py"
    a.parent.mkdir()
    a.write_text(src)
    first = _kernel_module(a, "kernels_install_a")
    assert not compiled.kernels_cached(first)  # never compiled
    assert first.kernel(1) == 2  # compiles, writes the cache
    assert compiled.kernels_cached(_kernel_module(a, "kernels_install_a_again"))
    b = tmp_path / "install_b" / "kernels.py"  # another install of the same sources
    b.parent.mkdir()
    b.write_text(src)
    assert any((tmp_path / "cache").rglob("kernels.*.nbi"))  # what the old check saw
    assert not compiled.kernels_cached(_kernel_module(b, "kernels_install_b"))
    a.write_text(src.replace("x + 1", "x + 2"))  # the file changed where it is: stale cache
    assert not compiled.kernels_cached(_kernel_module(a, "kernels_install_a_changed"))


def test_a_pass_after_warm_up_compiles_nothing() -> None:
    """estimate and run time the pass after :func:`warm_up` (the same settings and options on
    the log's first ticks): the timed pass adds no compiled signature to any of the package's
    kernels, so the µs per tick is not the compiler's (arm3, arm filter, smoother, the
    observers' signals recorded, as ``estimate --smooth`` runs it)."""
    from numba.core.dispatcher import Dispatcher

    from sea_multilink import SeaRobot
    from sea_multilink.estimation.estimator import EstimatorSettings, estimate_log, warm_up
    from sea_multilink.experiments.scenarios import excitation, run_scenario

    robot = SeaRobot.from_yaml("arm3")
    log = run_scenario(robot, excitation(robot, duration=0.2), seed=0).log
    settings = EstimatorSettings.from_config(robot, filter="arm")

    def signatures() -> int:
        mods = [m for n, m in list(sys.modules.items()) if n.startswith("sea_multilink")]
        return sum(
            len(f.signatures) for m in mods for f in vars(m).values() if isinstance(f, Dispatcher)
        )

    warm_up(robot, log, settings, smooth=True, signals=True)
    before = signatures()
    estimate_log(robot, log, settings, smooth=True, signals=True)
    assert signatures() == before


def test_the_packages_kernels_read_as_cached_once_run() -> None:
    """After a run (this test session's) the estimator's and simulator's kernels read as
    cached, though some of them (the smoother's, the gyros') may never have been compiled:
    a second `run` printed the compiling notice again."""
    from sea_multilink import SeaRobot
    from sea_multilink.estimation import kernels as est
    from sea_multilink.estimation.estimator import estimate_log
    from sea_multilink.experiments.scenarios import excitation, run_scenario
    from sea_multilink.sensors import kernels as sensors
    from sea_multilink.sim import kernels as sim

    robot = SeaRobot.from_yaml("paper_rig")
    estimate_log(robot, run_scenario(robot, excitation(robot, duration=0.1), seed=0).log)
    assert all(compiled.kernels_cached(m) for m in (est, sensors, sim))


def test_the_compile_notice_names_the_kernels_left_to_compile(monkeypatch) -> None:
    """After a `simulate` the estimator's kernels were still to compile, and the next
    `estimate` printed "compiling the estimator's and simulator's kernels, once per install"
    again: the notice names the sets not cached, and nothing when all are."""
    import sea_multilink.cli as cli
    from sea_multilink.estimation import kernels as est

    monkeypatch.setattr(cli, "kernels_cached", lambda m: m is not est)
    notice = cli.compile_notice()
    assert notice is not None and notice.startswith("compiling the estimator's kernels,")
    monkeypatch.setattr(cli, "kernels_cached", lambda m: True)
    assert cli.compile_notice() is None
