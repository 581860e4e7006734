"""Judging a pair (one simulator on one scenario against the reference): metrics, derived tolerances, the pair
runner, the term-level diagnosis, validity notes, results, the parallel runner and the comparison itself.

Layer 2: may import ``core`` and ``engines``.
"""
