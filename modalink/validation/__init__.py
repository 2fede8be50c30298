"""Validation: analytic references (closed forms the tests, examples and reports check against).

* :mod:`~modalink.validation.beams` — beam frequencies from their βL roots, the Timoshenko
  frequency equation, cantilever statics;
* :mod:`~modalink.validation.mikota` — the Mikota pair (eigenvalues exactly 1, 4, 9, …);
* :mod:`~modalink.validation.linkages` — closed-form four-bar and slider-crank kinematics;
* :mod:`~modalink.validation.integrators` — period elongation, algorithmic damping and spectral
  radius of the time integrators from their amplification matrices;
* :mod:`~modalink.validation.inertia` — eigenvalues of a pencil certified by Sturm counts in
  50-digit arithmetic (the reference of the eigen tests, where a dense ``eigh`` is not accurate
  enough);
* :mod:`~modalink.validation.enclosure` — a claimed eigenvalue proven within a tolerance by
  two such counts.

The studies that run analyses — modal against direct path (:mod:`modalink.analyses.compare`),
the stability of integrators and scenes (:mod:`modalink.analyses.stability`) — are analyses and
live in :mod:`modalink.analyses`. This package imports only the layers below the analyses.

Tests, examples and reports use the same references.
"""
