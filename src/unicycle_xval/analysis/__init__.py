"""The linear analysis: the analytic models' continuous and zero-order-hold linearisations, the closed discrete
PD loop, its poles and margins, the one recovery criterion; each engine's Jacobians, stability regions, LQR.

Layer 3: may import ``core``, ``engines`` and ``judge``.
"""
