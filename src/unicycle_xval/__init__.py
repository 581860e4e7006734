"""unicycle-xval: cross-validation of the MICYCLE unicycle model across analytic ODEs, MuJoCo, PyBullet and Pymunk.

Start with :func:`unicycle_xval.compare.compare` (or ``scripts/compare.py``); the plant contract every simulator
implements is in :mod:`unicycle_xval.plant`, the registry of simulators in :mod:`unicycle_xval.simulators`.
"""
