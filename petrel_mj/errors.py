"""Exceptions raised by petrel-mj; each message names what is at fault."""


class PetrelError(Exception):
    """Base class of every error petrel-mj raises on purpose."""


class ParameterError(PetrelError, ValueError):
    """A vehicle parameter file is missing a key, has an unknown one, or a bad value."""


class ControlError(PetrelError, ValueError):
    """A control name is unknown or its value is outside Table I or not finite."""


class SimulationDiverged(PetrelError, RuntimeError):
    """MuJoCo reported a warning or the state became non-finite during a step."""
