"""Exploration methods: random, sepa, info, glob, iglob (paper §III, Table 1)."""

from glx.methods.base import Method, Proposal, check_horizon
from glx.methods.glob import Glob
from glx.methods.iglob import IGlob
from glx.methods.info import Info
from glx.methods.planned import GlobalLocalMethod, PlannedMethod
from glx.methods.random import Random
from glx.methods.sepa import Sepa

__all__ = ["Glob", "GlobalLocalMethod", "IGlob", "Info", "Method", "PlannedMethod",
           "Proposal", "Random", "Sepa", "check_horizon"]
