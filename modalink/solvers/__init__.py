"""Solvers of modalink: certified eigen-solutions and time integration.

See :mod:`modalink.solvers.eigen` and :mod:`modalink.solvers.time`.
"""

from modalink.solvers.eigen import Certificate as Certificate
from modalink.solvers.eigen import Modes as Modes
from modalink.solvers.eigen import solve_modes as solve_modes
