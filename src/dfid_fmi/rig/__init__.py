"""Rigs: plants that play a drive and return a response (see :mod:`dfid_fmi.rig.base`)."""

from .base import Rig
from .fmu import FmuRig, read_fmu_description
from .noisy import NoisyRig
from .python import PythonRig
from .python_plants import PythonPlant

__all__ = ["Rig", "FmuRig", "PythonRig", "PythonPlant", "NoisyRig", "read_fmu_description"]
