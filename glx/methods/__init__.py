"""Exploration methods: random, sepa, info, glob, iglob (paper §III, Table 1); reach and mi,
glx's own beyond the paper; greedy, rhc, opax and imspe, the field's standard methods.
``glx.methods.catalog.method_names()`` lists every ``method=`` option.
"""

from glx.methods.base import Method, Proposal, Replan, check_horizon
from glx.methods.glob import Glob
from glx.methods.greedy import Greedy
from glx.methods.iglob import IGlob
from glx.methods.imspe import Imspe
from glx.methods.info import Info
from glx.methods.mi import MutualInformation
from glx.methods.opax import Opax
from glx.methods.planned import GlobalLocalMethod, PlannedMethod
from glx.methods.random import Random
from glx.methods.reach import Reach
from glx.methods.rhc import Rhc
from glx.methods.sepa import Sepa

__all__ = ["Glob", "GlobalLocalMethod", "Greedy", "IGlob", "Imspe", "Info", "Method",
           "MutualInformation", "Opax", "PlannedMethod", "Proposal", "Random", "Reach",
           "Replan", "Rhc", "Sepa", "check_horizon"]
