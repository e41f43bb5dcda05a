"""Where numba keeps the compiled kernels: a user cache directory, never the installed package.

numba's ``cache=True`` writes next to the module by default, i.e. into ``site-packages`` for a
regular install. pip's uninstall does not remove those files, and the leftover
``sea_multilink/`` directory then shadows a later (editable) install as an empty namespace
package. Importing this module before numba compiles anything points numba's cache at
``$NUMBA_CACHE_DIR`` when the user set it, else at the platform's user cache directory
(``~/.cache/sea-multilink/numba`` on Linux).
"""

from __future__ import annotations

import os
from pathlib import Path

import platformdirs

#: The cache directory numba uses for this package's kernels.
CACHE_DIR = Path(
    os.environ.get("NUMBA_CACHE_DIR") or platformdirs.user_cache_path("sea-multilink") / "numba"
)
os.environ["NUMBA_CACHE_DIR"] = str(CACHE_DIR)

import numba.core.config  # noqa: E402  (after NUMBA_CACHE_DIR is set)

# numba reads NUMBA_CACHE_DIR once, at its own import: if it was imported before us, set it.
numba.core.config.CACHE_DIR = str(CACHE_DIR)  # type: ignore[attr-defined]


def kernels_cached(module_file: str) -> bool:
    """True when numba's cache holds compiled functions of the module at ``module_file``."""
    stem = Path(module_file).stem
    return CACHE_DIR.is_dir() and any(CACHE_DIR.rglob(f"{stem}.*.nbi"))
