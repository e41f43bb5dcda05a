"""Where numba keeps the compiled kernels: a user cache directory, never the installed package,
one subdirectory per version of the kernels' sources.

numba's ``cache=True`` writes next to the module by default, i.e. into ``site-packages`` for a
regular install. pip's uninstall does not remove those files, and the leftover
``sea_multilink/`` directory then shadows a later (editable) install as an empty namespace
package. Importing this module before numba compiles anything points numba's cache at
``$NUMBA_CACHE_DIR`` when the user set it, else at the platform's user cache directory
(``~/.cache/sea-multilink/numba`` on Linux), in a subdirectory named by
:func:`kernel_sources_digest`.

Why the subdirectory: numba checks a cached function against its own source file only. The
estimator's fused ticks (``estimation/kernels.py``) call kernels of other modules
(``sensors/kernels.py``, ``estimation/observer_kernels.py``); after one of those changed, an
unchanged caller would load its cached machine code with the old callee compiled in. The
digest covers every module with a kernel, so any change compiles everything afresh.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import platformdirs

#: The package's directory (the kernels' sources).
PACKAGE_DIR = Path(__file__).resolve().parent


def kernel_sources_digest(root: Path = PACKAGE_DIR) -> str:
    """12 hex digits of SHA-256 over the relative path and bytes of every ``.py`` file under
    ``root`` that defines a numba kernel (contains ``@njit``), in path order."""
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        text = path.read_bytes()
        if b"@njit" in text:
            digest.update(path.relative_to(root).as_posix().encode() + b"\0" + text)
    return digest.hexdigest()[:12]


def _cache_dir() -> Path:
    base = os.environ.get("NUMBA_CACHE_DIR")
    root = Path(base) if base else platformdirs.user_cache_path("sea-multilink") / "numba"
    digest = kernel_sources_digest()
    # a child process inherits the directory set below: do not nest the digest twice
    return root if root.name == digest else root / digest


#: The cache directory numba uses for this package's kernels.
CACHE_DIR = _cache_dir()
os.environ["NUMBA_CACHE_DIR"] = str(CACHE_DIR)

import numba.core.config  # noqa: E402  (after NUMBA_CACHE_DIR is set)

# numba reads NUMBA_CACHE_DIR once, at its own import: if it was imported before us, set it.
numba.core.config.CACHE_DIR = str(CACHE_DIR)  # type: ignore[attr-defined]


def kernels_cached(module_file: str) -> bool:
    """True when numba's cache holds compiled functions of the module at ``module_file``."""
    stem = Path(module_file).stem
    return CACHE_DIR.is_dir() and any(CACHE_DIR.rglob(f"{stem}.*.nbi"))
