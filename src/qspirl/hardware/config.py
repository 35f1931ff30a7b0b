"""The ``hardware`` section of the pipeline config (paper §IV-D), as one validated dataclass."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields
from typing import Any

from ..constants import DEFAULT_BACKEND, SKIP_BACKEND
from ..env.state import NUM_STATES
from ..errors import ConfigError, reject_unknown_keys
from .backend_names import check_backend, is_local_backend, noisy_eval_enabled

#: The IBM Quantum channels ``QiskitRuntimeService`` accepts.
CHANNELS: tuple[str, ...] = ("ibm_quantum_platform", "ibm_cloud")


@dataclass(frozen=True)
class HardwareConfig:
    """The ``hardware`` section of the pipeline config; missing keys take these defaults."""

    backend: str = DEFAULT_BACKEND
    shots: int = 1024
    seed: int = 2000
    max_steps: int | None = None
    optimization_level: int = 1
    seed_transpiler: int = 1
    initial_layout: tuple[int, ...] | None = None
    channel: str = "ibm_quantum_platform"
    session: bool = True
    resilience_level: int = 0
    noisy_eval: bool | None = None
    noisy_eval_states: int | None = None

    def __post_init__(self) -> None:
        """Validate the fields that the schema cannot relate to each other, and the backend's name."""
        check_backend(self.backend)
        if self.shots < 1 or (self.max_steps is not None and self.max_steps < 1):
            raise ConfigError(f"hardware.shots={self.shots} and hardware.max_steps={self.max_steps} must be ≥ 1")
        if self.optimization_level not in (0, 1, 2, 3):
            raise ConfigError(f"hardware.optimization_level={self.optimization_level} must be 0, 1, 2 or 3")
        sample = self.noisy_eval_states
        if sample is not None and sample < 1:
            raise ConfigError(f"hardware.noisy_eval_states={sample} must be ≥ 1 (null: every state)")
        if sample is not None and sample > NUM_STATES:
            raise ConfigError(f"hardware.noisy_eval_states={sample}: the Q-table has {NUM_STATES} states")
        if self.channel not in CHANNELS:
            raise ConfigError(f"hardware.channel={self.channel!r} must be one of {', '.join(CHANNELS)}")

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> HardwareConfig:
        """Build from the config mapping; an unknown key is a ConfigError naming the allowed ones."""
        reject_unknown_keys("hardware", values, [f.name for f in fields(cls)])
        values = dict(values)
        if values.get("initial_layout") is not None:
            values["initial_layout"] = tuple(int(q) for q in values["initial_layout"])
        return cls(**values)

    def to_dict(self) -> dict[str, Any]:
        """Plain values, for JSON."""
        values = asdict(self)
        values["initial_layout"] = None if self.initial_layout is None else list(self.initial_layout)
        return values

    @property
    def skipped(self) -> bool:
        """True when the config asks for no hardware run."""
        return self.backend == SKIP_BACKEND

    @property
    def local(self) -> bool:
        """True when the circuits are simulated on this machine (no account needed)."""
        return is_local_backend(self.backend)

    @property
    def runs_noisy_eval(self) -> bool:
        """True when the noisy Q-table evaluation runs: ``noisy_eval``, or if null, on local backends only."""
        return noisy_eval_enabled(self.to_dict())
