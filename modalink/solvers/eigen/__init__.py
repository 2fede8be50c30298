"""Certified eigen-solutions of the modal path ``K phi = omega^2 M phi``.

One entry point, :func:`solve_modes`, with the backends ``"subspace"`` (Bathe-Wilson
subspace iteration), ``"arpack"`` (scipy ``eigsh``), ``"slepc"`` (slepc4py, optional extra)
and ``"dense"`` (LAPACK, reference for small models). Every result is a :class:`Modes` with
a :class:`Certificate` (residuals, M-orthogonality, Sturm count, rounding check). Modal quantities:
:func:`participation` and :func:`mac`.
"""

from modalink.solvers.eigen.certificate import Certificate, certify, normalize
from modalink.solvers.eigen.interface import SOLVERS, Modes, solve_modes
from modalink.solvers.eigen.modal import Participation, mac, participation

__all__ = [
    "SOLVERS",
    "Certificate",
    "Modes",
    "Participation",
    "certify",
    "mac",
    "normalize",
    "participation",
    "solve_modes",
]
