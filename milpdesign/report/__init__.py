"""Reports: catalog tables, figures and the per-study README written from computed fronts."""
from milpdesign.model.text import slug

__all__ = ["slug"]
