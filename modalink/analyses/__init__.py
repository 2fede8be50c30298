"""The analyses a scene can ask for, each a function returning an immutable result."""

from modalink.analyses.modes import ModalAnalysis, modal_analysis
from modalink.analyses.summary import ModelSummary, summarize

__all__ = ["ModalAnalysis", "ModelSummary", "modal_analysis", "summarize"]
