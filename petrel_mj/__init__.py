"""petrel-mj: the PETREL hybrid-driven underwater glider in MuJoCo."""
import platform as _platform
import sys as _sys

# Offscreen rendering defaults to EGL on Linux (Mesa runs it on the CPU), OSMesa if EGL
# cannot start. MuJoCo and dm_control read MUJOCO_GL when first imported: choose before them.
if _platform.system() == "Linux" and "mujoco" not in _sys.modules:
    from petrel_mj import _gl_probe

    _gl_probe.choose()
from petrel_mj.errors import ControlError, ParameterError, PetrelError, SimulationDiverged
from petrel_mj.params import CONTROL_NAMES, VehicleParams, load
from petrel_mj.sim import STATE_COLUMNS, Simulation

__version__ = "0.1.0"
__all__ = ["CONTROL_NAMES", "STATE_COLUMNS", "ControlError", "ParameterError", "PetrelError",
           "Simulation", "SimulationDiverged", "VehicleParams", "load"]
