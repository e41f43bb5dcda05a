"""Seeing the results: the paper's figures, the run report, and the meshcat viewer.

The plotting and viewing stack (matplotlib, meshcat) is the optional dependency group
``viz`` (``pip install 'sea-multilink[viz]'``): a headless estimator or a rig runner does not
need it. This package's ``__init__`` imports neither, so the commands can say what is missing
(:func:`require_viz`) instead of failing at start-up; its submodules need them.
"""

from __future__ import annotations

import importlib.util

from sea_multilink.errors import MissingDependencyError

#: The modules of the ``viz`` group, as imported.
VIZ_MODULES = ("matplotlib", "meshcat", "zmq", "umsgpack")

DEFAULT_TORQUE_SCALE = 20.0  # [N·m per m of arrow]
DEFAULT_FPS = 30.0  # [frames/s] of an animation
DEFAULT_TIMEOUT = 15.0  # [s] for the server to start and for each command to be answered


def missing_viz() -> list[str]:
    """The modules of the ``viz`` group that cannot be imported (empty: all there)."""
    return [m for m in VIZ_MODULES if importlib.util.find_spec(m) is None]


def require_viz(what: str) -> None:
    """Raise MissingDependencyError naming ``what`` and the pip command unless the ``viz``
    group is installed."""
    missing = missing_viz()
    if missing:
        raise MissingDependencyError(
            f"{what} needs the plotting and viewing packages ({', '.join(missing)} missing): "
            "pip install 'sea-multilink[viz]'"
        )
