"""The package's exception hierarchy: every error mjdmc raises derives from MjdmcError."""


class MjdmcError(Exception):
    """Root of all mjdmc errors."""


class ConfigError(MjdmcError, ValueError):
    """Bad input: the message names the field and what was expected."""


class SimulationError(MjdmcError, RuntimeError):
    """The simulation could not continue (e.g. the physics diverged)."""
