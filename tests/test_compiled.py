"""numba's cache directory: outside the package, one per version of the kernels' sources."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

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
