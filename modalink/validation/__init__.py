"""Validation: analytic references and the evidence that the two paths agree.

* :mod:`~modalink.validation.beams` — beam frequencies from their βL roots, the Timoshenko
  frequency equation, cantilever statics;
* :mod:`~modalink.validation.mikota` — the Mikota pair (eigenvalues exactly 1, 4, 9, …);
* :mod:`~modalink.validation.linkages` — closed-form four-bar and slider-crank kinematics;
* :mod:`~modalink.validation.integrators` — period elongation, algorithmic damping and spectral
  radius of the time integrators from their amplification matrices;
* :mod:`~modalink.validation.compare` — modal against direct path: error norms against run time;
* :mod:`~modalink.validation.stability` — stability studies of integrators and scenes.

Tests, examples and reports use the same references.
"""
