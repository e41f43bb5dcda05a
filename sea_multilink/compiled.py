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
from types import ModuleType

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


def kernels_cached(module: ModuleType) -> bool:
    """True when numba will load, not compile, the module's kernels: its cache holds an index
    for this very source file (numba keys it by the file's directory and a hash of its
    contents: another install's files, in another directory, are not this one's, and this
    one compiles afresh), and every index there is fresh. Kernels without an index (never
    run by this install: the smoother's before a first ``--smooth``) do not count.

    Until 2026-12-17 this looked for any ``<module stem>.*.nbi`` file under the cache
    directory: every install of the same sources shares it (one subdirectory per install
    path), and the three ``kernels.py`` share the stem, so after a reinstall it said "cached"
    and ``run`` compiled for 9 s without a notice. Asks numba's own cache objects (not a
    public API: anything unexpected there reads as "not cached", i.e. a notice too many)."""
    from numba.core.dispatcher import Dispatcher

    kernels = [
        f
        for f in vars(module).values()
        if isinstance(f, Dispatcher) and f.py_func.__module__ == module.__name__
    ]
    try:
        files = [f._cache._cache_file for f in kernels]  # type: ignore[attr-defined]
        # a kernel this install never ran (the smoother's without --smooth) has no index
        present = [c for c in files if os.path.exists(c._index_path)]
        return bool(present) and all(bool(c._load_index()) for c in present)  # {}: stale
    except Exception:  # numba's internals changed: say "compiling"
        return False
