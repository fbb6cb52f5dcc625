"""Phantom stage: synthetic cardiac CTA cases with ground truth, in the dataset layout."""

from .config import GENERATOR_VERSION, PhantomConfig
from .generate import generate, generate_case

__all__ = ["GENERATOR_VERSION", "PhantomConfig", "generate", "generate_case"]
