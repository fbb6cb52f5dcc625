"""snaptune: simulation-ready volumetric meshes of the aortic root from cardiac CTA."""

__version__ = "0.1.0"
