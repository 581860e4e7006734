"""Writing what a run found: the document model and its Markdown/HTML renderers, provenance, plots, video,
the output folder's atomic swap, and the measured figures the README tables are rendered from.

Layer 4: may import ``core``, ``engines``, ``judge`` and ``analysis``.
"""
