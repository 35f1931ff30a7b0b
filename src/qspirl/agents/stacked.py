"""K Q-networks of one agent and shape computed together: their parameters stacked along a leading
run axis, so that one batched operation serves all K runs of a training bundle
(:func:`qspirl.training.trainer.train_bundle`).

A stack is built from K ordinary networks (:func:`qspirl.agents.networks.build_network`, each
initialised from its own run seed) and read back as K ordinary state dicts, so a model trained in a
bundle is an ordinary model. Each Linear is one ``baddbmm`` over the runs, each spiking layer one
call of its neuron's BPTT with per-run kernels (:mod:`qspirl.agents.spiking`), the circuit one
simulator batch of every run's inputs (:func:`qspirl.agents.vqc.expval_z_runs`). Every per-run
quantity comes from an operation whose per-run shape does not depend on K, which is what makes a
run's numbers independent of the bundle it trains in (tests/unit/agents/test_stacked.py checks the
stack against the single networks and one run's bits alone and in bundles).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import torch

from ..errors import ConfigError
from . import linear_native
from .encoding import poisson_encode
from .networks import QNetwork, max_over_steps
from .spiking import SURROGATE_SLOPE, THRESHOLD, _NorseBPTT, _SynapticBPTT, norse_constants, synaptic_constants
from .vqc import expval_z_runs, pennylane_expval_z

#: Hidden activation name → its function (the functional form of networks.ACTIVATIONS).
ACTIVATION_FUNCTIONS: dict[str, Callable[[torch.Tensor], torch.Tensor]] = {
    "relu": torch.relu,
    "tanh": torch.tanh,
    "sigmoid": torch.sigmoid,
}
#: The Linear layers of each agent's network, input to output, by their names in its state dict.
LINEARS: dict[str, dict[str, tuple[str, ...]]] = {
    "mlp": {"dense": ("layers.0", "layers.2", "layers.4")},
    "qmlp": {"pre": ("pre.0", "pre.2"), "post": ("post.0", "post.2")},
    "snn": {"spiking": ("stack.linears.0", "stack.linears.1"), "post": ("head",)},
    "qsnn": {"spiking": ("stack.linears.0", "stack.linears.1"), "post": ("post.0", "post.2")},
}

#: At most this many circuits go through the simulator at once (whole runs; a run's batch at least):
#: the state of 8 qubits for 640 circuits, 1.3 MB of complex64, stays in cache, and a bundle of
#: 16 QSNN runs simulated as one batch of 2,048 was slower than in chunks (benchmarks/README.md).
CIRCUIT_BATCH: int = 640

Params = dict[str, torch.Tensor]


def linear(x: torch.Tensor, params: Params, name: str) -> torch.Tensor:
    """The stacked Linear ``name`` on x (K, N, in): one ``baddbmm`` of the K runs' weights, on the native
    kernels where they give its bits (:mod:`qspirl.agents.linear_native`)."""
    weight, bias = params[f"{name}.weight"], params[f"{name}.bias"]
    if linear_native.worth(x):
        return _NativeLinear.apply(x, weight, bias)
    return linear_native.torch_product("forward", x, weight, bias)


class _NativeLinear(torch.autograd.Function):
    """``baddbmm(bias, x, Wᵀ)`` and its gradients, each product on the native kernels where they give
    torch's bits on its operands, else the very op autograd runs for ``baddbmm`` (so the same bits either way)."""

    @staticmethod
    def forward(ctx, x, weight, bias):
        ctx.save_for_backward(x, weight)
        return linear_native.product("forward", x, weight, bias)

    @staticmethod
    @torch.autograd.function.once_differentiable
    def backward(ctx, grad):
        x, weight = ctx.saved_tensors
        grad_x = linear_native.product("input_grad", grad, weight) if ctx.needs_input_grad[0] else None
        grad_w = linear_native.product("weight_grad", x, grad).transpose(1, 2) if ctx.needs_input_grad[1] else None
        grad_bias = None
        if ctx.needs_input_grad[2]:
            # sum_to_size, as autograd reduces a broadcast bias (a single row passes unchanged, −0 included)
            grad_bias = grad.sum_to_size(grad.shape[0], 1, weight.shape[1]).squeeze(1)
        return grad_x, grad_w, grad_bias


class StackedNetwork:
    """K networks of one agent and one shape; parameters live outside (the learner's online and
    target stacks), so one stack of constants serves both."""

    def __init__(self, networks: Sequence[QNetwork], device: torch.device | str = "cpu") -> None:
        if not networks:
            raise ConfigError("a stack needs at least one network")
        self.agent = networks[0].agent
        if any(network.agent != self.agent for network in networks):
            raise ConfigError("a stack holds networks of one agent")
        self.device = torch.device(device)
        self.templates = list(networks)
        self.names = [name for name, _ in networks[0].named_parameters()]
        self.is_spiking = networks[0].is_spiking
        self._set_constants()

    @property
    def hparams(self) -> list:
        """Each run's hyperparameters."""
        return [network.hparams for network in self.templates]

    def __len__(self) -> int:
        return len(self.templates)

    def initial_parameters(self) -> list[torch.Tensor]:
        """The K networks' parameters stacked (K, ...) as leaf tensors that require grad, in :attr:`names` order."""
        own = [dict(network.named_parameters()) for network in self.templates]
        return [
            torch.stack([params[name].detach() for params in own]).to(self.device).requires_grad_(True)
            for name in self.names
        ]

    def keep(self, runs: Sequence[int]) -> None:
        """Keep only the runs at positions ``runs`` (the others left the bundle)."""
        self.templates = [self.templates[r] for r in runs]
        self._set_constants()

    def state_dict_of(self, params: Sequence[torch.Tensor], run: int) -> dict[str, torch.Tensor]:
        """Run ``run``'s state dict, as its own network's (buffers included), on the CPU."""
        state = self.templates[run].state_dict()
        for name, value in zip(self.names, params, strict=True):
            state[name] = value[run].detach().to("cpu").clone()
        return state

    # ------------------------------------------------------------------------------------------
    # Constants of each run
    # ------------------------------------------------------------------------------------------

    def _set_constants(self) -> None:
        """Per-run activations and, for spiking networks, neuron kernels and rates, stacked."""
        hparams = self.hparams
        self.activations = [getattr(hp, "activation", "relu") for hp in hparams]
        if not self.is_spiking:
            return
        self.num_steps = hparams[0].num_steps
        dtype = torch.float32
        if hparams[0].neuron == "norse":
            pairs = [norse_constants(hp.tau_mem, hp.tau_syn, self.num_steps, dtype) for hp in hparams]
        else:
            pairs = [
                synaptic_constants(n.stack.neurons[0].alpha.clamp(0, 1), n.stack.neurons[0].beta.clamp(0, 1),
                                   self.num_steps, dtype)
                for n in self.templates
            ]  # fmt: skip
        self.kernels = torch.stack([kernel for kernel, _ in pairs]).to(self.device)
        self.rates = torch.stack([rate for _, rate in pairs]).view(-1, 1).to(self.device)

    # ------------------------------------------------------------------------------------------
    # Forward passes
    # ------------------------------------------------------------------------------------------

    def named(self, params: Sequence[torch.Tensor]) -> Params:
        """The stacked parameters by name."""
        return dict(zip(self.names, params, strict=True))

    def activate(self, x: torch.Tensor) -> torch.Tensor:
        """Each run's hidden activation on its slice of x (K, ...)."""
        kinds = set(self.activations)
        if len(kinds) == 1:
            return ACTIVATION_FUNCTIONS[kinds.pop()](x)
        return torch.stack([ACTIVATION_FUNCTIONS[kind](x[r]) for r, kind in enumerate(self.activations)])

    def circuit(self, x: torch.Tensor, params: Params) -> torch.Tensor:
        """⟨Z_i⟩ (K, N, q) of each run's circuit on its inputs x (K, N, q)."""
        scaling, weights = params["vqc.scaling"], params["vqc.weights"]
        if self.hparams[0].quantum_backend == "pennylane":
            return torch.stack([pennylane_expval_z(x[r], scaling[r], weights[r]) for r in range(len(self))])
        per_call = max(1, CIRCUIT_BATCH // x.shape[1])
        chunks = [slice(r, r + per_call) for r in range(0, len(self), per_call)]
        return torch.cat([expval_z_runs(x[c], scaling[c], weights[c]) for c in chunks])

    def forward(
        self, params: Sequence[torch.Tensor], x: torch.Tensor, generators: Sequence[torch.Generator]
    ) -> torch.Tensor:
        """Q-values (K, N, 5) for one-hot states x (K, N, 29); spiking runs draw their spikes from
        their own ``generators``."""
        if self.is_spiking:
            return self.forward_spikes(params, self.encode(x, generators))
        p = self.named(params)
        if self.agent == "mlp":
            first, second, out = LINEARS["mlp"]["dense"]
            hidden = self.activate(linear(self.activate(linear(x, p, first)), p, second))
            return linear(hidden, p, out)
        first, second = LINEARS["qmlp"]["pre"]
        inputs = linear(self.activate(linear(x, p, first)), p, second)
        return self._dense_head(self.circuit(inputs, p), p, self.activate)

    def encode(self, x: torch.Tensor, generators: Sequence[torch.Generator]) -> torch.Tensor:
        """Poisson input spikes (K, T, N, 29), each run's from its own generator and encoder settings."""
        trains = [self.encode_run(r, x[r], generator) for r, generator in enumerate(generators)]
        return torch.stack(trains).to(self.device)

    def encode_run(self, run: int, x: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        """Poisson input spikes (T, N, 29) on the CPU of run ``run`` for its states x (N, 29), from ``generator``."""
        hp = self.hparams[run]
        return poisson_encode(x.cpu(), hp.f_max, hp.dt, hp.num_steps, generator)

    def forward_spikes(self, params: Sequence[torch.Tensor], spikes: torch.Tensor) -> torch.Tensor:
        """Q-values (K, N, 5) for input spikes (K, T, N, 29) of a spiking stack."""
        p = self.named(params)
        runs, steps, batch, _ = spikes.shape
        x = spikes.to(params[0].dtype)
        for name in LINEARS[self.agent]["spiking"]:
            current = linear(x.reshape(runs, steps * batch, -1), p, name)
            x = self._neurons(current.view(runs, steps, -1)).view(runs, steps, batch, -1)
        if self.hparams[0].readout == "max":
            last = max_over_steps(x.transpose(0, 1))
        else:
            last = x.mean(dim=1)
        if self.agent == "snn":
            return linear(last, p, LINEARS["snn"]["post"][0])
        return self._dense_head(self.circuit(last, p), p, torch.relu)

    def _neurons(self, current: torch.Tensor) -> torch.Tensor:
        """Spikes (K, T, M) of each run's neurons driven by ``current`` (K, T, M)."""
        hp = self.hparams[0]
        if hp.neuron == "norse":
            return _NorseBPTT.apply(current, self.kernels, self.rates, hp.norse_reset == "graph")
        return _SynapticBPTT.apply(current, self.kernels, self.rates, THRESHOLD, SURROGATE_SLOPE)

    def _dense_head(self, x: torch.Tensor, p: Params, activate: Callable[[torch.Tensor], torch.Tensor]) -> torch.Tensor:
        """The classical layers after the circuit: Linear q → h, activation, Linear h → 5."""
        first, second = LINEARS[self.agent]["post"]
        return linear(activate(linear(x, p, first)), p, second)
