"""The registry of transition methods: one entry per method, everything else derives from it.

A method is either closed-form (`fill`: a function of the baselines' signature, run window by
window) or learned (`mask_mode`: the PMT network run in that mask mode, from the checkpoint
file `checkpoint`, loaded by `load_blender` when the file exists). `seamed` methods get the C2
seam correction (`seams`) after filling. The blender's method list, its checks, the loaded
variants and the evaluations' method lists (they iterate `Blender.methods`) all read this
registry, so adding a method is registering it here or beside its function (baselines.py
registers its own) plus naming it in proto.v1.blend.BlendMethod for the HTTP service.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from services.blender.domain.model_config import MaskMode

# (context_rot (C, J, 4), context_root (C, 3), target_rot (G, J, 4), target_root (G, 3), n)
# -> (rot (n, J, 4), root (n, 3)); see baselines.py for the frame times.
FillFn = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int], tuple[np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class TransitionMethod:
    """How one named method fills a transition."""

    name: str
    fill: FillFn | None = None  # closed-form generator
    mask_mode: MaskMode | None = None  # learned generator: the PMT model in this mask mode
    checkpoint: str | None = None  # file of the learned method's weights, in the checkpoint folder
    seamed: bool = False  # joined to context and target by the C2 seam correction

    def __post_init__(self) -> None:
        if (self.fill is None) == (self.mask_mode is None):
            raise ValueError(f"method {self.name!r}: give exactly one of fill (closed-form) and mask_mode (learned)")
        if self.mask_mode is not None and not self.checkpoint:
            raise ValueError(f"learned method {self.name!r} needs its checkpoint file name")

    @property
    def learned(self) -> bool:
        return self.mask_mode is not None


_REGISTRY: dict[str, TransitionMethod] = {}


def register_method(method: TransitionMethod, *, replace: bool = False) -> TransitionMethod:
    """Add a method (in registration order, which is the order `Blender.methods` lists)."""
    if method.name in _REGISTRY and not replace:
        raise ValueError(f"transition method {method.name!r} is already registered")
    _REGISTRY[method.name] = method
    return method


def unregister_method(name: str) -> None:
    """Remove a method (tests that register a toy one take it out again)."""
    _REGISTRY.pop(name, None)


def closed_form(name: str, *, seamed: bool = False) -> Callable[[FillFn], FillFn]:
    """Decorator: register a fill function as the closed-form method `name`."""

    def wrap(fn: FillFn) -> FillFn:
        register_method(TransitionMethod(name, fill=fn, seamed=seamed))
        return fn

    return wrap


def _builtins() -> dict[str, TransitionMethod]:
    # baselines.py registers its methods on import; importing it here (not at the top: it
    # imports this module) makes the registry complete whoever asks first
    import services.blender.domain.baselines  # noqa: F401

    return _REGISTRY


def get_method(name: str) -> TransitionMethod | None:
    return _builtins().get(name)


def method_names() -> list[str]:
    """Every registered method, closed-form ones first (as registered), then learned ones."""
    methods = _builtins().values()
    return [m.name for m in methods if not m.learned] + [m.name for m in methods if m.learned]


def learned_methods() -> dict[str, TransitionMethod]:
    return {m.name: m for m in _builtins().values() if m.learned}


# The learned methods: the paper's model and its two ablations (services/blender/training
# trains them; checkpoints/card.json reports them). "pmt" is the main model, the default.
for _name, _mode in (("pmt", MaskMode.pmt), ("pmt_no_pg", MaskMode.no_pg), ("pmt_no_pg_no_dam", MaskMode.no_pg_no_dam)):
    register_method(TransitionMethod(_name, mask_mode=_mode, checkpoint=f"{_name}.pt", seamed=True))
