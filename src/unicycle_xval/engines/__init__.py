"""One adapter per engine, each a :class:`~unicycle_xval.core.plant.Plant` (the numbered contract in
``unicycle_xval.core.plant``), with the engine's model-file handling beside it: ``analytic`` (the two ODE models),
``mujoco`` (+ ``mujoco_model``, the MJCF), ``pybullet`` (+ ``urdf``), ``drake``, ``pymunk``; ``planar`` and
``hub`` are what several adapters share; ``pinocchio_terms`` reads the URDF's M, C, G with Pinocchio.

Layer 1: may import ``core`` only. An adapter is reached through the registry (``core.simulators``), which imports
it on first use, so a missing engine fails only the runs that need it.
"""
