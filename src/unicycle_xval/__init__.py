"""unicycle-xval: cross-validation of the MICYCLE unicycle model across analytic ODEs and physics engines.

Start with ``unicycle-xval compare`` (or ``scripts/compare.py``), which runs
:func:`unicycle_xval.judge.compare.compare` and writes the report. The package is layered; a sub-package imports
only those above it in this list (``tests/test_structure.py`` enforces it):

``core``
    parameters, equations of motion, controller, sensor, the plant contract, the closed loop, trajectories,
    scenarios, the simulator registry, model cards and model files;
``engines``
    one adapter per engine (a :class:`~unicycle_xval.core.plant.Plant`) and its model-file handling;
``judge``
    metrics, tolerances, the pair runner, the diagnosis, results and the comparison;
``analysis``
    the linear analysis (continuous and ZOH models, closed loop, poles, margins, recovery), engine Jacobians,
    stability regions, LQR;
``report``
    the document model and its renderers, provenance, plots, video, outputs, the measured figures;
``studies``
    sweeps, convergence, ablation, the Section 7.2 study, the paper's claims and figures;
``integrations``
    Gymnasium, dm_control, the pytest plugin and the conformance matrix;
``cli``
    the ``unicycle-xval`` command (nothing else imports it).

:func:`model_file` gives the installed models.
"""

from __future__ import annotations

from importlib import metadata

from .core.modelfiles import MODEL_FILES, model_file

__all__ = ["MODEL_FILES", "model_file", "__version__"]

try:
    __version__ = metadata.version("unicycle-xval")
except metadata.PackageNotFoundError:  # run from a source tree that is not installed
    __version__ = "unknown"
