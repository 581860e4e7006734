"""The one trajectory type every simulator produces, with its CSV (a public contract) and NPZ forms."""

from __future__ import annotations

import io
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import numpy as np

from . import atomic

CSV_COLUMNS: tuple[str, ...] = ("t", "theta", "phi", "theta_dot", "phi_dot", "x", "u", "tau")
CSV_HEADER = ",".join(CSV_COLUMNS)
STATE_NAMES: tuple[str, ...] = ("theta", "phi", "theta_dot", "phi_dot")


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Samples at the control instants t_k = k h, k = 0..N (both ends included).

    ``state[k]`` is ``(theta, phi, theta_dot, phi_dot)`` at ``t[k]`` [rad, rad/s]; ``x[k]`` the axle position [m]
    (``rw * theta`` for a simulator that rolls ideally, measured for a contact simulator); ``u[k]`` [V] and
    ``tau[k]`` [N m] the control computed from ``state[k]`` and held until ``t[k+1]``. ``diagnostics`` holds
    per-sample engine figures (e.g. ``slip_m``), each an array of the same length.
    """

    t: np.ndarray
    state: np.ndarray
    x: np.ndarray
    u: np.ndarray
    tau: np.ndarray
    scenario: str = ""
    simulator: str = ""
    diagnostics: Mapping[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = len(self.t)
        if self.state.shape != (n, 4):
            raise ValueError(f"trajectory: state has shape {self.state.shape}, expected ({n}, 4)")
        for name in ("x", "u", "tau"):
            if getattr(self, name).shape != (n,):
                raise ValueError(f"trajectory: {name} has shape {getattr(self, name).shape}, expected ({n},)")
        for name, values in self.diagnostics.items():
            if np.shape(values) != (n,):
                raise ValueError(f"trajectory: diagnostic {name} has shape {np.shape(values)}, expected ({n},)")

    # Named views of the state columns.
    @property
    def theta(self) -> np.ndarray:
        return self.state[:, 0]

    @property
    def phi(self) -> np.ndarray:
        return self.state[:, 1]

    @property
    def theta_dot(self) -> np.ndarray:
        return self.state[:, 2]

    @property
    def phi_dot(self) -> np.ndarray:
        return self.state[:, 3]

    def __len__(self) -> int:
        return len(self.t)

    # --- CSV: the public, human-readable form -------------------------------------------------------------
    def to_csv_text(self) -> str:
        table = np.column_stack([self.t, self.state, self.x, self.u, self.tau])
        buf = io.StringIO()
        # %.17g round-trips every float64 exactly.
        np.savetxt(buf, table, fmt="%.17g", delimiter=",", header=CSV_HEADER, comments="")
        return buf.getvalue()

    def write_csv(self, path: str | Path) -> None:
        atomic.write_text(path, self.to_csv_text())

    @classmethod
    def read_csv(cls, path: str | Path, *, scenario: str = "", simulator: str = "") -> "Trajectory":
        path = Path(path)
        with path.open(encoding="utf-8") as fh:
            header = fh.readline().strip()
        if header != CSV_HEADER:
            raise ValueError(f"{path}: header is {header!r}, expected {CSV_HEADER!r}")
        table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
        return cls(t=table[:, 0], state=table[:, 1:5], x=table[:, 5], u=table[:, 6], tau=table[:, 7],
                   scenario=scenario, simulator=simulator)

    # --- NPZ: lossless, with diagnostics ------------------------------------------------------------------
    def write_npz(self, path: str | Path) -> None:
        buf = io.BytesIO()
        arrays = {"t": self.t, "state": self.state, "x": self.x, "u": self.u, "tau": self.tau,
                  "scenario": np.array(self.scenario), "simulator": np.array(self.simulator)}
        arrays.update({f"diag__{k}": np.asarray(v) for k, v in self.diagnostics.items()})
        np.savez(buf, **arrays)
        atomic.write_bytes(path, buf.getvalue())

    @classmethod
    def read_npz(cls, path: str | Path) -> "Trajectory":
        with np.load(path, allow_pickle=False) as z:
            diags = {k[len("diag__"):]: z[k] for k in z.files if k.startswith("diag__")}
            return cls(t=z["t"], state=z["state"], x=z["x"], u=z["u"], tau=z["tau"],
                       scenario=str(z["scenario"]), simulator=str(z["simulator"]), diagnostics=diags)

    def equals(self, other: "Trajectory") -> bool:
        """Bit-for-bit equality of every array (diagnostics included)."""
        same = all(np.array_equal(getattr(self, n), getattr(other, n)) for n in ("t", "state", "x", "u", "tau"))
        return (same and self.diagnostics.keys() == other.diagnostics.keys()
                and all(np.array_equal(v, other.diagnostics[k]) for k, v in self.diagnostics.items()))
