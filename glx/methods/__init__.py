"""Exploration methods: random, sepa, info, glob, iglob (paper §III, Table 1), and reach,
mi beyond the paper. ``glx.methods.catalog.method_names()`` lists every ``method=`` option.
"""

from glx.methods.base import Method, Proposal, check_horizon
from glx.methods.glob import Glob
from glx.methods.iglob import IGlob
from glx.methods.info import Info
from glx.methods.mi import MutualInformation
from glx.methods.planned import GlobalLocalMethod, PlannedMethod
from glx.methods.random import Random
from glx.methods.reach import Reach
from glx.methods.sepa import Sepa

__all__ = ["Glob", "GlobalLocalMethod", "IGlob", "Info", "Method", "MutualInformation",
           "PlannedMethod", "Proposal", "Random", "Reach", "Sepa", "check_horizon"]
