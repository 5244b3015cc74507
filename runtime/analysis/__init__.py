"""Analyses of a scenario's closed loop at a state (above the run: a state may come from one).

    linear     the eigenvalues of each robot's linearisation (the generated exact Jacobian),
               with the limit floor at 0 and above it: ``mmgen analyze``
"""
from mmgen.runtime.analysis.linear import (LinearAnalysis, Mode, RobotSpectrum, analysis_text,
                                           linear_analysis, on_target)

__all__ = ["LinearAnalysis", "Mode", "RobotSpectrum", "analysis_text", "linear_analysis", "on_target"]
