"""The plant and its loop, engine-free: parameters (Table 1, Table 3), the equations of motion, the controller,
the sensor, the stick-slip hub, the plant contract every simulator implements, the closed loop, trajectories,
scenarios, the simulator registry, model cards and model files.

Layer 0: imports nothing else of the package (the registry names engine adapters as strings and imports them
on first use).
"""
