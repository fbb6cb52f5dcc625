"""Template stage: the parametric hexahedral aortic-root template M0."""

from .build import build_template
from .params import RESOLUTIONS, Resolution, TemplateParams

__all__ = ["RESOLUTIONS", "Resolution", "TemplateParams", "build_template"]
