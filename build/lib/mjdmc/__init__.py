"""mjdmc: MuJoCo testbed for multiple quadcopters flown by distributed DMC.

Importing mjdmc never opens a display: MUJOCO_GL defaults to "disable" so that
dm_control's PyMJCF stays quiet on headless machines.
"""

import os

os.environ.setdefault("MUJOCO_GL", "disable")

from mjdmc.errors import ConfigError, MjdmcError, SimulationError  # noqa: E402

__all__ = ["ConfigError", "MjdmcError", "SimulationError"]
__version__ = "0.1.0"
