"""Localisation on a map: the likelihood field, the motion and sonar models, Monte Carlo
localisation (docs/localisation.md)."""

from __future__ import annotations

from navfusion.localise.field import LikelihoodField
from navfusion.localise.mcl import Estimate, MclConfig, MonteCarloLocaliser
from navfusion.localise.models import BeamModel, MotionNoise, odometry_step, sample_motion

__all__ = ["BeamModel", "Estimate", "LikelihoodField", "MclConfig",
           "MonteCarloLocaliser", "MotionNoise", "odometry_step", "sample_motion"]
