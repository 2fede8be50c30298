"""Solvers of modalink: certified eigen-solutions and time integration."""

from modalink.solvers.eigen import Certificate as Certificate
from modalink.solvers.eigen import Modes as Modes
from modalink.solvers.eigen import solve_modes as solve_modes
