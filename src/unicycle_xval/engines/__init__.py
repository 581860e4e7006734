"""One adapter per engine, each a :class:`~unicycle_xval.plant.Plant` (see ``unicycle_xval.plant``)."""
