"""modalink: kineto-elastodynamics of linkage mechanisms."""

__version__ = "0.1.0"
