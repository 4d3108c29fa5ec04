"""Online recognition of a partner's motion and the matching response (Yamane et al. 2013).

``PairedDatabase`` / ``build_paired``   tree + graphs of the observed agent, per-frame partner links
``build_single``                        the same for labelled single-agent clips (no partner)
``Recognizer``                          ``update(observation) -> Match`` in O(tree depth) per frame
``ActionClassifier``                    label of a partial clip, confidence growing with evidence
``ArmModel`` / ``RetargetStream``       DLS inverse kinematics + smoothing to a robot arm stream

``motorbase.recognition.evaluation`` measures a recognizer on held-out recordings;
``motorbase.recognition.cli_support`` is the work behind ``motorbase recognize``.
"""

from .classify import (
                       ActionClassifier,
                       Classification,
                       ClassificationReport,
                       confusion_matrix,
                       evaluate_classifier,
)
from .features import FeatureMap, FeatureStream, augment, stack_window, window_activity
from .paired import (
                       PairedDatabase,
                       build_paired,
                       build_single,
                       load_paired,
                       paired_recordings,
                       save_paired,
                       store_recordings,
                       subset_paired,
)
from .recognizer import Match, Recognizer, working_level
from .retarget import ArmModel, RetargetStream, RobotCommand, RobotTrajectory

__all__ = ["ActionClassifier", "ArmModel", "Classification", "ClassificationReport",
           "FeatureMap", "FeatureStream", "Match", "PairedDatabase", "Recognizer",
           "RetargetStream", "RobotCommand", "RobotTrajectory", "augment", "build_paired", "build_single",
           "confusion_matrix", "evaluate_classifier", "load_paired", "paired_recordings",
           "save_paired", "stack_window", "store_recordings", "subset_paired",
           "window_activity", "working_level"]
