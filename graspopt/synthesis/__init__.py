"""Grasp synthesis on meshes: antipodal parallel-jaw and multi-finger grasps."""

from .antipodal import synthesize_antipodal
from .multifinger import synthesize_multifinger
from .constraints import ApproachCone, SupportPlane
from .gripper import ParallelJawGripper
from .results import SynthesisResult, SynthesizedGrasp

__all__ = ["synthesize_antipodal", "synthesize_multifinger", "ParallelJawGripper", "SynthesisResult", "SynthesizedGrasp",
           "SupportPlane", "ApproachCone"]
