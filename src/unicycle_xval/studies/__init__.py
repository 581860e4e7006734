"""Studies built on the comparison: parameter sweeps, convergence, the hidden-defaults ablation, the Section
7.2 study, the paper's claims and its figures redrawn.

Layer 5: may import every layer below (``core`` to ``report``).
"""
