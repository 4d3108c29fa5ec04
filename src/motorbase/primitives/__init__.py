"""Movement primitives: discrete, modified (joining), Cartesian and rhythmic DMPs; ProMP, ProDMP."""

from ._base import Primitive, load_primitive
from ._runner import Runner
from .cartesian_dmp import CartesianDMP, CartesianDMPRunner
from ._joining import JoinedModifiedDMP, fit_segments
from ._moving_target import ModifiedDMPRunner
from .dmp import DMP, DMPRunner, FIT_METHODS, PRESETS, SCALINGS
from .modified_dmp import MODIFIED_FIT_METHODS, MODIFIED_SCALINGS, TARGET_SHAPES, ModifiedDMP
from .frequency import (AdaptiveFrequencyOscillator, DrivenRollout, OscillatorTrace, PeriodEstimate,
                        drive, estimate_period, fundamental_phase, lock_in_time, transient_end)
from .periodic_cartesian import PeriodicCartesianDMP, PeriodicCartesianRunner
from .rhythmic_dmp import RHYTHMIC_FIT_METHODS, PeriodicRunner, RhythmicDMP, orbital_distance
from .transient_rhythmic_dmp import (RING_SPACINGS, TRANSIENT_FIT_METHODS, HopfTransientsWarning,
                                     TransientRhythmicDMP)
from .promp import ProMP
from .prodmp import ProDMP
from ._promp_blend import blend_promps
from .quaternion_dmp import (QUATERNION_FIT_METHODS, QUATERNION_PRESETS, QUATERNION_SCALINGS,
                             QuaternionDMP, QuaternionDMPRunner)

__all__ = ["Primitive", "load_primitive", "Runner", "DMP", "DMPRunner", "FIT_METHODS",
           "PRESETS", "SCALINGS", "QuaternionDMP", "QuaternionDMPRunner", "QUATERNION_FIT_METHODS",
           "QUATERNION_PRESETS", "QUATERNION_SCALINGS", "CartesianDMP", "CartesianDMPRunner",
           "ModifiedDMP", "ModifiedDMPRunner", "JoinedModifiedDMP", "fit_segments", "TARGET_SHAPES",
           "MODIFIED_SCALINGS", "MODIFIED_FIT_METHODS", "RhythmicDMP", "PeriodicRunner",
           "orbital_distance", "RHYTHMIC_FIT_METHODS", "TransientRhythmicDMP", "HopfTransientsWarning",
           "RING_SPACINGS",
           "TRANSIENT_FIT_METHODS", "PeriodicCartesianDMP", "PeriodicCartesianRunner",
           "AdaptiveFrequencyOscillator", "OscillatorTrace", "PeriodEstimate", "DrivenRollout", "drive",
           "estimate_period", "fundamental_phase", "lock_in_time", "transient_end",
           "ProMP", "ProDMP", "blend_promps"]
