"""What a network is, without torch: the schema of ``conf/model`` and what a checkpoint must match
(imported by the config schema, so that loading a config does not import torch)."""

from __future__ import annotations

from dataclasses import asdict, dataclass

from ddtp.bounds import MISSING, bounded


@dataclass
class ModelSpec:
    """What a checkpoint must match to be used: axis, history, rate, architecture."""

    name: str
    axis: str
    history: int
    hidden: list[int]
    negative_slope: float
    rate_hz: float
    generation: int


@dataclass
class Architecture:
    """A model's network f_nlm (2.4) (Fig. 2.4), the schema of ``conf/model/<name>.yaml``: the input
    history n_h in samples of r at ``rate_hz`` (NL2: 200 at 400 Hz, 0.5 s), the hidden layers'
    widths and the leaky-ReLU slope.  :meth:`spec` is one axis's network of one generation."""

    name: str
    history: int = bounded(MISSING, ge=1)
    hidden: list[int] = bounded(MISSING, ge=1)
    negative_slope: float = bounded(MISSING, ge=0.0)
    rate_hz: float = bounded(MISSING, gt=0.0)

    def spec(self, axis: str, generation: int) -> ModelSpec:
        return ModelSpec(axis=axis, generation=generation, **asdict(self))
