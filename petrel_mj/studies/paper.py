"""Analyses of the shipped studies of the paper's conclusions (filled in below)."""
from __future__ import annotations

ANALYSES = {}
