"""petrel-mj: the PETREL hybrid-driven underwater glider in MuJoCo."""
from petrel_mj.errors import ControlError, ParameterError, PetrelError, SimulationDiverged
from petrel_mj.params import CONTROL_NAMES, VehicleParams, load
from petrel_mj.sim import STATE_COLUMNS, Simulation

__version__ = "0.1.0"
__all__ = ["CONTROL_NAMES", "STATE_COLUMNS", "ControlError", "ParameterError", "PetrelError",
           "Simulation", "SimulationDiverged", "VehicleParams", "load"]
