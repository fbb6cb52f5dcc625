r"""Function-preserving widening of a trained snap network (Net2WiderNet, Chen et al. 2016).

A network trained at base width b is grown to base width k·b (k an integer) so that the wider
one computes exactly the same control values and affine parameters; fine-tuning then starts
from the trained function instead of from scratch. Each channel c of a layer with C channels
becomes k copies j = c, c + C, ..., c + (k-1) C:

* the copies' incoming weights, biases and instance-norm scale/shift are those of c, so every
  copy carries the same activation (instance norm sees identical statistics);
* a layer that reads them divides c's outgoing weight by k, so the k copies sum to the old input:
  W'[:, j] = W[:, j mod C] / k.

Where a layer reads a concatenation (decoder: [upsampled, skip]), each part is widened on its own;
the affine head reads the bottleneck pooled to 2³ and flattened channel-major, so its input index
c·8 + s maps to (c mod C)·8 + s. Dropout in the encoder makes the copies diverge once training
resumes (they see different channel masks), which breaks the symmetry.
"""

from __future__ import annotations

import torch
import torch.nn as nn


def _index(new: int, old: int, parts: int = 1, inner: int = 1) -> torch.Tensor:
    """Old index of every new index along a dimension of ``parts`` concatenated, widened blocks.

    Each block holds ``old // parts`` channels of ``inner`` consecutive entries (the flattened
    2³ cells of the affine head's input), widened to ``new // parts`` channels."""
    if new % old:
        raise ValueError(f"cannot widen {old} channels to {new}: the new width must be a whole multiple")
    c_old, c_new = old // (parts * inner), new // (parts * inner)
    j = torch.arange(new)
    part, rest = j // (c_new * inner), j % (c_new * inner)
    channel, cell = rest // inner, rest % inner
    return part * c_old * inner + (channel % c_old) * inner + cell


def _widen(tensor: torch.Tensor, shape: torch.Size, in_dim: int | None, parts: int = 1, inner: int = 1) -> torch.Tensor:
    """``tensor`` copied to ``shape``; the input dimension ``in_dim`` is divided by the widening factor."""
    out = tensor
    for dim, (new, old) in enumerate(zip(shape, tensor.shape)):
        if new == old:
            continue
        is_input = dim == in_dim
        out = out.index_select(dim, _index(new, old, parts if is_input else 1, inner if is_input else 1))
        if is_input:
            out = out / (new // old)
    return out


def widen_state(state: dict[str, torch.Tensor], net: nn.Module, prefix: str = "net.") -> dict[str, torch.Tensor]:
    """``state`` (a snap model's state dict) with every ``prefix`` tensor widened to ``net``'s shapes.

    ``net`` is the wider :class:`~snaptune.snap.network.SnapUNet`; tensors that already fit are kept."""
    out = dict(state)
    for name, module in net.named_modules():
        if isinstance(module, nn.ConvTranspose3d):
            in_dim = 0
        elif isinstance(module, (nn.Conv3d, nn.Linear)):
            in_dim = 1
        elif isinstance(module, nn.InstanceNorm3d):
            in_dim = None
        else:
            continue
        parts = 2 if name.startswith("dec.") and (name.endswith("conv1") or name.endswith("skip.0")) else 1
        inner = 8 if name == "affine" else 1
        for pname, param in module.named_parameters(recurse=False):
            key = f"{prefix}{name}.{pname}"
            if key in state and state[key].shape != param.shape:
                if state[key].dim() != param.dim():
                    raise ValueError(f"{key}: {tuple(state[key].shape)} cannot be widened to {tuple(param.shape)}")
                out[key] = _widen(state[key], param.shape, in_dim if pname == "weight" else None, parts, inner)
    return out
