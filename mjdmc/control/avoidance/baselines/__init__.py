"""The field's avoidance methods as baselines, flown by the same DMC on the same plant (docs/arena.md).

Importing this package registers "orca" (van den Berg et al. 2011), "cbf"
(Wang, Ames and Egerstedt 2017) and "bvc" (Zhou et al. 2017).
"""

from mjdmc.control.avoidance.baselines import bvc, cbf, orca  # noqa: F401  (register "bvc", "cbf", "orca")
