"""The analyses a scene can ask for, each a function returning an immutable result.

Also the studies that run analyses: modal against direct (:mod:`modalink.analyses.compare`) and
the stability of the integrators and of a scene (:mod:`modalink.analyses.stability`).
"""

from modalink.analyses.modes import ModalAnalysis, modal_analysis
from modalink.analyses.summary import ModelSummary, summarize

__all__ = ["ModalAnalysis", "ModelSummary", "modal_analysis", "summarize"]
