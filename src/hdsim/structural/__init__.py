"""Structural adaptation: fuzzy FA1/FA2 and Sanner–Slotine thresholds (thesis ch. 5)."""

from hdsim.structural.rules import (
    STRUCTURAL,
    FuzzyParams,
    FuzzyRule,
    SannerParams,
    SannerRule,
    StaticParams,
    StaticRule,
)

__all__ = ["STRUCTURAL", "FuzzyParams", "FuzzyRule", "SannerParams", "SannerRule",
           "StaticParams", "StaticRule"]
