"""The same networks written as a researcher would write them, for the benchmark only
(``python -m src.bench peers``): plain eager PyTorch (``plain``) and PyTorch Geometric
(``pyg``, the ``bench`` extra). Built with the same sizes, loaded with the same weights
(``load_weights``), they give the same outputs (``tests/test_peers.py``), so the benchmark
compares speed alone."""

from __future__ import annotations

from torch import nn

# Our parameter names -> a peer's, where they differ: the library GRU's layer suffix, and
# the PyG processor's blocks, which hold their own edge and node MLPs.
_RENAMES = (("gru.weight_ih_l0", "gru.weight_ih"), ("gru.weight_hh_l0", "gru.weight_hh"),
            ("gru.bias_ih_l0", "gru.bias_ih"), ("gru.bias_hh_l0", "gru.bias_hh"))


def peer_name(name: str, peer: nn.Module) -> str:
    """The name a parameter of ours has in ``peer``."""
    for old, new in _RENAMES:
        name = name.replace(old, new)
    for kind, mlp in (("edge_blocks.", "edge_mlp."), ("node_blocks.", "node_mlp.")):
        if name.startswith(kind) and hasattr(peer, "blocks"):
            index, rest = name[len(kind) :].split(".", 1)
            name = f"blocks.{index}.{mlp}{rest}"
    return name


def load_weights(peer: nn.Module, ours: nn.Module) -> nn.Module:
    """``peer`` with ``ours``' parameters (every one, by name; raises if any is left out)."""
    peer.load_state_dict({peer_name(name, peer): value for name, value in ours.state_dict().items()}, strict=True)
    return peer


def peer_of(module, kind: str) -> nn.Module:
    """The ``kind`` ("plain" or "pyg") peer of a SimulatorModule's network, with the same
    sizes and weights, on its device."""
    from src.models.mpnn import EncodeProcessDecode
    from src.models.piers import Piers

    ours = module.net
    sizes = {**module.io_sizes, **{k: v for k, v in module.hparams.net.items() if k != "_target_"}}
    if kind == "plain":
        from src.peers.plain import PlainEncodeProcessDecode as Mpnn
        from src.peers.plain import PlainPiers as Recurrent
    else:
        from src.peers.pyg import PygEncodeProcessDecode as Mpnn
        from src.peers.pyg import PygPiers as Recurrent
    cls = {Piers: Recurrent, EncodeProcessDecode: Mpnn}[type(ours)]
    return load_weights(cls(**sizes), ours).to(next(ours.parameters()).device)
