"""Identifying the unicycle from a log with every simulator: the log (:mod:`.log`), the problem and its one
residual (:mod:`.problem`), the fits (:mod:`.fit`: scipy; :mod:`.sysid`: MuJoCo through ``mujoco.sysid``), the
cross-engine comparison of the estimates (:mod:`.compare`) and synthetic logs with a known truth
(:mod:`.synthetic`)."""
