"""Exporting a trained PMT to ONNX (torch's TorchScript-based exporter), and checking the export.

The graph is the whole generation of `PMTModel.forward` for a fixed number of iterations (the
loop is unrolled), with the batch and window length dynamic. Only the last iteration's state
is an output: that is all the blender uses.
"""

from __future__ import annotations

import io
import warnings
from collections.abc import Sequence

import numpy as np
import torch

from services.blender.domain.checkpoint import CheckpointError
from services.blender.domain.model import PMTModel

OPSET = 17


class _LastState(torch.nn.Module):
    def __init__(self, model: PMTModel, iterations: int) -> None:
        super().__init__()
        self.model, self.iterations = model, iterations

    def forward(self, x: torch.Tensor, nmissing: torch.Tensor, nvalid: torch.Tensor) -> torch.Tensor:
        return self.model(x, nmissing, nvalid, iterations=self.iterations)[-1]


def probe_batch(frame_size: int, context: int, target: int, nmissing: Sequence[int], seed: int = 0
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x, nmissing, nvalid): random windows of `nmissing` missing frames each, padded to the
    longest, for tracing and the parity check."""
    rng = np.random.default_rng(seed)
    missing = np.asarray(nmissing, dtype=np.int64)
    nvalid = missing + context + target
    x = rng.standard_normal((len(missing), int(nvalid.max()), frame_size)).astype(np.float32)
    x[np.arange(x.shape[1])[None, :] >= nvalid[:, None]] = 0.0
    return x, missing, nvalid


def export_network(model: PMTModel, iterations: int) -> bytes:
    """The ONNX bytes of `model` run for `iterations` iterations."""
    cfg = model.cfg
    probe = probe_batch(cfg.frame_size, cfg.context_frames, cfg.target_frames, (12, 30, 5))
    x, nmissing, nvalid = (torch.from_numpy(a) for a in probe)
    buffer = io.BytesIO()
    with warnings.catch_warnings():
        # quiet: the tracer's notes on Python-side shape checks, the exporter's deprecation notice
        # type ignore: torch annotates `f` as a path, though it writes to file-like objects too
        warnings.simplefilter("ignore")
        torch.onnx.export(
            _LastState(model.eval(), iterations), (x, nmissing, nvalid), buffer,  # type: ignore[arg-type]
            input_names=["x", "nmissing", "nvalid"], output_names=["state"],
            dynamic_axes={"x": {0: "batch", 1: "frames"}, "nmissing": {0: "batch"}, "nvalid": {0: "batch"},
                          "state": {0: "batch", 1: "frames"}},
            opset_version=OPSET, dynamo=False,
        )
    return buffer.getvalue()


def check_parity(model: PMTModel, graph: bytes, iterations: int, tolerance: float) -> float:
    """Largest |torch - onnxruntime| on probe batches of other sizes and lengths than the traced
    one (up to the longest transition); raises CheckpointError above `tolerance`."""
    import onnxruntime as ort

    session = ort.InferenceSession(graph, providers=["CPUExecutionProvider"])
    cfg = model.cfg
    worst = 0.0
    for seed, lengths in enumerate(((40, 7, 22, cfg.max_transition), (9,)), start=1):
        x, nmissing, nvalid = probe_batch(cfg.frame_size, cfg.context_frames, cfg.target_frames, lengths, seed)
        expected = model.infer(x, nmissing, nvalid, iterations)
        got = session.run(None, {"x": x, "nmissing": nmissing, "nvalid": nvalid})[0]
        worst = max(worst, float(np.abs(expected - got).max()))
    if not worst <= tolerance:
        raise CheckpointError(f"the ONNX export differs from the torch model by {worst:.2e} (> {tolerance:.0e})")
    return worst


__all__ = ["OPSET", "check_parity", "export_network", "probe_batch"]
