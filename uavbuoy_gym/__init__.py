"""uavbuoy-gym: the tethered quadrotor UAV-buoy system of Kourani & Daher (ICRA 2021).

Importing the package registers the Gymnasium environment ``uavbuoy/UAVBuoy-v0``.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numba
from gymnasium.envs.registration import register, registry

__version__ = "0.1.0"

ENV_ID = "uavbuoy/UAVBuoy-v0"


def _numba_cache_dir() -> str:
    """A cache folder keyed by the source of this package and of ``agents``.

    numba invalidates a cached kernel only when its own file changes, not when a function it
    inlines from another module does; keying the folder by all the sources makes any edit
    recompile everything once instead of running stale machine code.
    """
    here = Path(__file__).resolve().parent
    digest = hashlib.sha1(numba.__version__.encode())
    for root in (here, here.parent / "agents"):
        for path in sorted(root.rglob("*.py")):
            digest.update(path.read_bytes())
    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "uavbuoy_gym"
    return str(base / "numba" / digest.hexdigest()[:16])


if "NUMBA_CACHE_DIR" not in os.environ:  # a user's own choice wins
    numba.config.CACHE_DIR = _numba_cache_dir()

if ENV_ID not in registry:
    register(
        id=ENV_ID,
        entry_point="uavbuoy_gym.envs.uavbuoy_env:UAVBuoyEnv",
        vector_entry_point="uavbuoy_gym.envs.vector_env:UAVBuoyVectorEnv",
        max_episode_steps=3000,  # 60 s at the default 50 Hz
    )
