"""Evaluation harness: recipes of scenarios × models → the paper's tables with honest statistics."""
