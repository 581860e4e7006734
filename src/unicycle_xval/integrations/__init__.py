"""The suite inside other people's tools: a Gymnasium environment, a dm_control task, the pytest plugin and
the conformance matrix it generates.

Layer 6: may import every layer below; only ``cli`` is above.
"""
