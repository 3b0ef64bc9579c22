"""The trainable torch form of a guess network (`cdprkit.fk.network` has the layout and the numpy form).

torch is imported here only: solving never needs it.
"""

from __future__ import annotations

import numpy as np
import torch

from ..fk.network import NetworkSpec, monomials


def torch_model(spec: NetworkSpec):
    """The trainable torch module for `spec` (normalised features in, normalised outputs out)."""
    activations = {
        "tanh": torch.tanh,
        "relu": torch.relu,
        "silu": torch.nn.functional.silu,
        "gelu": torch.nn.functional.gelu,
        "logistic": torch.sigmoid,
    }

    class GroupedMLP(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.spec = spec
            self.act = activations[spec.activation]
            widths = spec.widths
            self.layers = torch.nn.ModuleList()
            for fan_in, fan_out in zip(widths[:-1], widths[1:]):
                layer = torch.nn.Module()
                bound = 1.0 / fan_in**0.5  # torch.nn.Linear's default initialisation, per group
                layer.weight = torch.nn.Parameter(torch.empty(spec.groups, fan_in, fan_out).uniform_(-bound, bound))
                layer.bias = torch.nn.Parameter(torch.empty(spec.groups, 1, fan_out).uniform_(-bound, bound))
                self.layers.append(layer)
            if spec.skip_degree:
                index = torch.tensor(monomials(spec.inputs, spec.skip_degree), dtype=torch.long)
                self.register_buffer("monomial_index", index, persistent=False)
                self.skip = torch.nn.Module()
                # The polynomial is fitted by least squares and then frozen; the MLP's output is
                # scaled by the polynomial's residual spread, so the MLP learns O(1) values.
                self.skip.weight = torch.nn.Parameter(
                    torch.zeros(spec.groups, len(index), spec.outputs_per_group), requires_grad=False
                )
                self.register_buffer("residual_scale", torch.ones(spec.groups, 1, spec.outputs_per_group))

        def forward(self, x):  # x (N, m) -> (N, f*3)
            h = x.unsqueeze(0).expand(spec.groups, *x.shape)
            last = len(self.layers) - 1
            for j, layer in enumerate(self.layers):
                h = torch.baddbmm(layer.bias, h, layer.weight)
                if j < last:
                    h = self.act(h)
            if spec.skip_degree:
                extended = torch.cat([torch.ones_like(x[:, :1]), x], dim=1)
                h = h * self.residual_scale + torch.matmul(extended[:, self.monomial_index].prod(dim=-1), self.skip.weight)
            return torch.cat(list(h.unbind(0)), dim=-1)

    return GroupedMLP()


def torch_state_arrays(model) -> dict[str, np.ndarray]:
    """The module's parameters as numpy arrays under the saved names."""
    arrays = {name: p.detach().cpu().numpy().copy() for name, p in model.named_parameters()}
    if getattr(model, "spec", None) is not None and model.spec.skip_degree:
        arrays["residual.scale"] = model.residual_scale.detach().cpu().numpy().copy()
    return arrays
