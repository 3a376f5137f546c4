"""Network-level properties: the fused teacher-forced pass equals the step loop, and
runs are deterministic."""
from __future__ import annotations

import os
import shutil
import time

import pytest
import torch

from src.models.graph_inputs import StepInputs, select_step
from src.models.incidence import EdgeIndex
from src.models.mpnn import EncodeProcessDecode
from src.models.piers import Piers

N, E = 11, 20
SENDERS = torch.cat([torch.arange(10), torch.arange(1, 11)])
RECEIVERS = torch.cat([torch.arange(1, 11), torch.arange(10)])


def inputs(b: int, w: int) -> StepInputs:
    g = torch.Generator().manual_seed(0)
    return StepInputs(
        torch.randn(b, w, N, 9, generator=g), torch.randn(b, w, N, 3, generator=g),
        torch.randn(b, w, E, 6, generator=g), torch.randn(b, w, 2, generator=g), EdgeIndex(SENDERS, RECEIVERS, N),
    )


@pytest.mark.parametrize(
    "net, hidden",
    [
        (Piers(9, 3, 6, 2, 3, hidden_size=6, node_size=9, width=32, layers=2, message_passing=1), 6),
        (Piers(9, 3, 6, 2, 3, hidden_size=6, node_size=9, width=32, layers=2, message_passing=3), 6),
        (Piers(9, 3, 6, 2, 3, hidden_size=6, node_size=9, width=32, layers=2, message_passing=1, frame=[3, 4]), 6),
        (Piers(9, 3, 6, 2, 3, hidden_size=6, node_size=9, width=32, layers=2, message_passing=3, frame=[0, 5]), 6),
        (EncodeProcessDecode(9, 3, 6, 2, 3, latent=32, width=32, layers=2, message_passing=2), 0),
    ],
)
def test_window_pass_equals_the_step_by_step_loop(net, hidden):
    torch.manual_seed(0)
    x = inputs(4, 7)
    h0 = torch.randn(4, E, hidden)
    fused, h_fused = net.unroll(x, h0)
    h, steps = h0, []
    for k in range(7):
        a, h = net.step(select_step(x, k), h)
        steps.append(a)
    torch.testing.assert_close(fused, torch.stack(steps, 1), rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(h_fused, h, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("message_passing", [1, 3])
def test_gradients_agree_between_the_two_paths(message_passing):
    torch.manual_seed(0)
    net = Piers(9, 3, 6, 2, 3, hidden_size=6, node_size=9, width=32, layers=2, message_passing=message_passing)
    x, h0 = inputs(2, 5), torch.randn(2, E, 6)
    net.unroll(x, h0)[0].square().sum().backward()
    fused = [p.grad.clone() for p in net.parameters()]
    net.zero_grad()
    h, total = h0, 0
    for k in range(5):
        a, h = net.step(select_step(x, k), h)
        total = total + a.square().sum()
    total.backward()
    for a, b in zip(fused, (p.grad for p in net.parameters())):
        torch.testing.assert_close(a, b, rtol=1e-4, atol=1e-5)


def _needs_kernel() -> None:
    from src.models import fused_gru

    if shutil.which(os.environ.get("CC", "cc")) is None:
        pytest.skip("no C compiler: the fused GRU kernel cannot be built here")
    assert fused_gru.library(6) is not None, "a C compiler is there, but the GRU kernel did not build"


def test_kernel_builds_only_in_a_folder_no_one_else_can_write(tmp_path, monkeypatch, caplog):
    import stat

    from src.models import fused_gru

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    folder = fused_gru.kernel_folder()
    assert folder.is_relative_to(tmp_path) and stat.S_IMODE(folder.stat().st_mode) == 0o700
    folder.chmod(0o777)  # as a shared temporary folder: anyone could plant a library there
    with pytest.raises(RuntimeError, match="not this user's own"):
        fused_gru.kernel_folder()
    assert fused_gru.library.__wrapped__(6) is None  # torch's operations instead, with a warning
    assert "not this user's own" in caplog.text


def test_kernel_builds_unused_for_a_month_are_pruned_when_one_is_made(tmp_path, monkeypatch):
    """Each source version leaves its builds in the cache: a new build deletes those no
    process has loaded for UNUSED_DAYS, and a load keeps its own build fresh."""
    from src.models import fused_gru

    _needs_kernel()
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    folder = fused_gru.kernel_folder()
    old, recent, other = (folder / f"fused_gru_6_{n}.so" for n in ("old", "recent", "other"))
    for path in (old, recent, other):
        path.write_bytes(b"")
    month = time.time() - (fused_gru.UNUSED_DAYS + 1) * 86400
    os.utime(old, (month, month))
    (folder / "notes.txt").write_text("not a build")
    os.utime(folder / "notes.txt", (month, month))
    built = fused_gru._build(5)
    assert built.exists() and not old.exists() and recent.exists() and other.exists()
    assert (folder / "notes.txt").exists()
    os.utime(built, (month, month))
    assert fused_gru._build(5) == built and built.stat().st_mtime > month + 86400  # a load refreshes it


@pytest.mark.parametrize(
    "steps, dtype, tol, hidden",
    [
        (1, torch.float64, 1e-12, 6),
        (1, torch.float32, 1e-5, 6),
        (7, torch.float32, 1e-5, 6),
        (7, torch.float32, 1e-5, 8),
        (7, torch.float32, 1e-5, 17),
        (7, torch.float32, 1e-5, 32),
    ],
    ids=["torch-step", "fused-step", "fused-sequence", "fused-sequence-8", "fused-sequence-wide", "fused-sequence-32"],
)
def test_the_edge_gru_matches_the_library_gru_in_values_and_gradients(steps, dtype, tol, hidden):
    """In float64 a step runs as EdgeGRU's torch operations (longer sequences go to the
    library itself), in float32 as its C kernel (50 rows: full blocks of 8 and a partial
    one; the gates of 6 or 8 channels, 18 or 24 wide, and states of 17 and 32 channels move as
    transposed chunks of one block's width and the rest through scratch memory)."""
    if dtype == torch.float32:
        _needs_kernel()
    _matches_the_library_gru(steps, dtype, tol, hidden)


def _matches_the_library_gru(steps: int, dtype: torch.dtype, tol: float, hidden: int) -> None:
    from src.models.gru import EdgeGRU

    torch.manual_seed(0)
    gru = EdgeGRU(11, hidden).to(dtype)
    x = torch.randn(50, steps, 11, dtype=dtype, requires_grad=True)
    h0 = torch.randn(1, 50, hidden, dtype=dtype, requires_grad=True)
    results = []
    for forward in (gru.forward, lambda a, b: torch.nn.GRU.forward(gru, a, b)):
        gru.zero_grad()
        x.grad = h0.grad = None
        out, last = forward(x, h0)
        (out.sin().sum() + last.square().sum()).backward()
        results.append([out, last, x.grad, h0.grad, *(p.grad for p in gru.parameters())])
    for mine, library in zip(*results):
        torch.testing.assert_close(mine, library, rtol=tol, atol=tol)


def test_the_fused_gru_step_equals_its_torch_operations_and_keeps_nan_to_its_row():
    """``cell`` on gates with leading axes, by the kernel and by torch operations, in
    values and in the gradients of inputs and weights; a NaN input comes out where the
torch operations put it, in its own row only."""
    from src.models.gru import EdgeGRU

    _needs_kernel()
    torch.manual_seed(0)
    gru = EdgeGRU(11, 6)
    gates = (3 * torch.randn(3, 37, 18)).requires_grad_()
    h = torch.randn(3, 37, 6, requires_grad=True)
    weight = torch.randn(3, 37, 6)
    results = []
    for step in (gru.cell, gru.torch_cell):
        gru.zero_grad()
        gates.grad = h.grad = None
        out = step(gates, h)
        (out * weight).sum().backward()
        results.append([out, gates.grad, h.grad, gru.weight_hh_l0.grad, gru.bias_hh_l0.grad])
    for fused, plain in zip(*results):
        torch.testing.assert_close(fused, plain, rtol=1e-5, atol=1e-6)
    with torch.no_grad():
        spoiled = gates.detach().clone()
        spoiled[1, 5, 13] = float("nan")
        out = gru.cell(spoiled, h)
        torch.testing.assert_close(out, gru.torch_cell(spoiled, h), rtol=1e-5, atol=1e-6, equal_nan=True)
    assert out[1, 5].isnan().any() and out[:, :5].isfinite().all() and out[:, 6:].isfinite().all()


@pytest.mark.parametrize("frame", ["none", "data", "learned"])
@pytest.mark.parametrize("hidden", [5, 6, 32])
@pytest.mark.parametrize("outputs", ["both", "sums only"])
def test_the_fused_edge_step_equals_gather_step_and_sum(outputs, hidden, frame):
    """``edge_step`` by the kernel equals the gather of the end nodes' gate shares, the
    torch step and the sum at the receivers (``receiver_sums``, with frame columns the
    states' products too), in values and gradients, the frame's where it asks for one;
    with the new states unused (the last message-passing step of a window) their
    gradient is None. Four graphs of 3 blocks: units of 3 graphs, the last one partial;
    32 channels: the gate products in chains of 8."""
    from src.models.gru import EdgeGRU

    _needs_kernel()
    g = torch.Generator().manual_seed(1)
    n, e, b = 9, 23, 4
    edges = EdgeIndex(torch.randint(0, n, (e,), generator=g), torch.randint(0, n, (e,), generator=g), n)
    gru = EdgeGRU(11, hidden)
    edge_gates = torch.randn(b, e, 3 * hidden, generator=g, requires_grad=True)
    ends = torch.randn(b, n, 2, 3 * hidden, generator=g, requires_grad=True)
    h = torch.randn(b, e, hidden, generator=g, requires_grad=True)
    columns = None if frame == "none" else torch.randn(b, e, 3, generator=g, requires_grad=frame == "learned")
    width = hidden * (1 if columns is None else 4)
    weights = torch.randn(b, e, hidden, generator=g), torch.randn(b, n, width, generator=g)
    results = []
    for fused in (True, False):
        gru.fused = fused
        gru.zero_grad()
        edge_gates.grad = ends.grad = h.grad = None
        if columns is not None:
            columns.grad = None
        new, summed = gru.edge_step(edge_gates, ends, h, edges, columns)
        assert summed.shape == (b, n, width)
        loss = (summed * weights[1]).sum() + ((new * weights[0]).sum() if outputs == "both" else 0)
        loss.backward()
        grads = [edge_gates.grad, ends.grad, h.grad, gru.weight_hh_l0.grad, gru.bias_hh_l0.grad]
        results.append([new, summed, *grads, None if columns is None else columns.grad])
    for fused, plain in zip(*results):
        torch.testing.assert_close(fused, plain, rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("path", ["edge step", "edge step, small graphs", "sequence"])
def test_the_fused_kernels_give_the_same_bits_on_one_thread_and_on_two(path):
    """The kernels split rows into units (runs of whole graphs; chunks of 8 blocks) that
    write disjoint outputs and add their weight gradients in unit order, so every output
    and gradient is bitwise the same for any thread count. Sizes give several units, a
    partial last block per graph, units of 3 small graphs with a partial last one and,
    for the sequence, a partial last chunk."""
    from src.models.gru import EdgeGRU

    _needs_kernel()
    g = torch.Generator().manual_seed(2)
    gru = EdgeGRU(11, 6)
    if path.startswith("edge step"):
        n, e, b = (40, 150, 5) if path == "edge step" else (11, 20, 8)
        edges = EdgeIndex(torch.randint(0, n, (e,), generator=g), torch.randint(0, n, (e,), generator=g), n)
        inputs = [torch.randn(b, e, 18, generator=g), torch.randn(b, n, 2, 18, generator=g)]
        inputs.append(torch.randn(b, e, 6, generator=g))
        frame = torch.randn(b, e, 2, generator=g)
        run = lambda a, c, h: gru.edge_step(a, c, h, edges, frame)  # noqa: E731
    else:
        inputs = [torch.randn(300, 4, 11, generator=g), torch.randn(1, 300, 6, generator=g)]
        run = gru.forward
    threads = torch.get_num_threads()
    results = []
    try:
        for count in (1, 2):
            torch.set_num_threads(count)
            gru.zero_grad()
            leaves = [t.clone().requires_grad_() for t in inputs]
            outputs = run(*leaves)
            sum((o.sin() * (k + 1)).sum() for k, o in enumerate(outputs)).backward()
            results.append([*outputs, *(t.grad for t in leaves), gru.weight_hh_l0.grad, gru.bias_hh_l0.grad])
    finally:
        torch.set_num_threads(threads)
    for one, two in zip(*results):
        assert torch.equal(one, two)


@pytest.mark.skipif(not os.path.exists("/proc/self/maps"), reason="needs /proc/self/maps to list loaded libraries")
def test_the_kernel_runs_on_the_openmp_runtime_torch_loaded():
    """Built with OpenMP, the kernel must share torch's libgomp: a second runtime's
    threads would compete with torch's for the cores."""
    from src.models import fused_gru

    _needs_kernel()
    with open("/proc/self/maps") as maps:
        runtimes = {line.split()[-1] for line in maps if any(n in line for n in ("libgomp", "libiomp", "libomp"))}
    assert len(runtimes) <= 1, f"two OpenMP runtimes loaded: {sorted(runtimes)}"
    shared = [os.path.basename(r) for r in runtimes] == ["libgomp.so.1"]
    assert fused_gru._openmp_flags("#define __GNUC__ 12") == (["-fopenmp"] if shared else []), runtimes
    assert fused_gru._openmp_flags("#define __GNUC__ 4\n#define __clang__ 1") == [], "clang links its own libomp"


def test_without_a_compiler_the_gru_warns_once_and_runs_as_torch_operations(monkeypatch, caplog):
    from src.models import fused_gru
    from src.models.gru import EdgeGRU

    monkeypatch.setenv("CC", "no-such-compiler")
    fused_gru.library.cache_clear()
    try:
        gru = EdgeGRU(11, 6)
        gates, h = torch.randn(40, 18), torch.randn(40, 6)
        with caplog.at_level("WARNING"):
            out = gru.cell(gates, h)
            gru.cell(gates, h)
        torch.testing.assert_close(out, gru.torch_cell(gates, h), rtol=0, atol=0)
        [warning] = [r.getMessage() for r in caplog.records if "fused_gru.c" in r.getMessage()]
        assert "no-such-compiler" in warning and "torch operations" in warning
    finally:
        fused_gru.library.cache_clear()


@pytest.mark.parametrize("frame", [[], [3, 4, 5]])
def test_piers_step_equals_the_plain_concatenated_gru_input(frame):
    """The step's GRU gates, built from parts (edge share once, node shares at the nodes),
    equal the library GRU on the concatenated edge and end-node inputs (Eq. 9); with frame
    columns, the node update also gets each receiver's sum of states times each of them."""
    torch.manual_seed(0)
    net = Piers(9, 3, 6, 2, 3, hidden_size=6, node_size=9, width=32, layers=2, message_passing=3, frame=frame)
    net = net.double()
    x = inputs(2, 1)
    x = StepInputs(*(t[:, 0].double() for t in (x.node, x.force, x.edge, x.globals)), x.edges)
    h0 = torch.randn(2, E, 6, dtype=torch.float64)

    def plain(x, h):
        z = net.encode(x.node)
        for _ in range(net.message_passing):
            gru_in = torch.cat([x.edge, z[:, SENDERS], z[:, RECEIVERS]], -1).reshape(2 * E, 1, -1)
            h = torch.nn.GRU.forward(net.gru, gru_in, h.reshape(1, 2 * E, -1))[0].reshape(2, E, -1)
            framed = torch.zeros(2, N, 6 * len(frame), dtype=h.dtype)
            for e, r in enumerate(RECEIVERS.tolist()):  # edge by edge: h_c x_f summed over the edges into r
                for c in range(6):
                    for k, f in enumerate(frame):
                        framed[:, r, c * len(frame) + k] += h[:, e, c] * x.edge[:, e, f]
            summed = torch.cat([torch.zeros(2, N, 6, dtype=h.dtype).index_add(1, RECEIVERS, h), framed], -1)
            glob = x.globals[:, None].expand(2, N, 2)
            z = net.node_update(torch.cat([z, x.force, summed, glob], -1))
        return net.decoder(z), h

    for mine, reference in zip(net.step(x, h0), plain(x, h0)):
        torch.testing.assert_close(mine, reference, rtol=1e-10, atol=1e-12)


def test_baseline_step_equals_the_plain_concatenated_edge_input():
    """Baseline I's edge blocks, their first layer applied in parts (edge share, end-node
    shares at the nodes), equal the blocks on the concatenated (edge, sender, receiver)
    latents, in values and gradients."""
    torch.manual_seed(0)
    net = EncodeProcessDecode(9, 3, 6, 2, 3, latent=32, width=16, layers=2, message_passing=3).double()
    x = inputs(2, 1)
    x = StepInputs(*(t[:, 0].double() for t in (x.node, x.force, x.edge, x.globals)), x.edges)

    def plain(x):
        glob = x.globals[:, None].expand(2, N, 2)
        v = net.node_encoder(torch.cat([x.node, x.force, glob], -1))
        e = net.edge_encoder(x.edge)
        for edge_block, node_block in zip(net.edge_blocks, net.node_blocks):
            e = e + edge_block(torch.cat([e, v[:, SENDERS], v[:, RECEIVERS]], -1))
            v = v + node_block(torch.cat([v, torch.zeros_like(v).index_add(1, RECEIVERS, e)], -1))
        return net.decoder(v)

    grads = []
    for run in (lambda: net.step(x, torch.zeros(2, E, 0))[0], lambda: plain(x)):
        net.zero_grad()
        out = run()
        out.square().sum().backward()
        grads.append((out.detach(), [p.grad.clone() for p in net.parameters()]))
    (mine, mine_grads), (reference, reference_grads) = grads
    torch.testing.assert_close(mine, reference, rtol=1e-10, atol=1e-12)
    for a, b in zip(mine_grads, reference_grads):
        torch.testing.assert_close(a, b, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("scene", ["beam", "mesh"])
def test_features_made_on_demand_equal_the_full_set(scene):
    from src.graphs.beam import BeamGraph
    from src.graphs.mesh import MeshGraph

    g = torch.Generator().manual_seed(0)
    if scene == "beam":
        graph = BeamGraph(torch.rand(4, 2, generator=g), [[0, 1], [1, 2], [2, 3]], torch.zeros(4, 3), 1e-3, 9.8)
    else:
        graph = MeshGraph(torch.rand(4, 3, generator=g), torch.rand(4, 3, generator=g), [[0, 1, 2], [1, 3, 2]],
                          [0, 0, 3, 0], torch.zeros(4, 3, dtype=torch.bool), 1e-3, 9.8)
    history = torch.randn(2, 3, 4, 3, generator=g, dtype=torch.float64)
    force = torch.randn(2, 4, 3, generator=g, dtype=torch.float64)
    for features in (graph.node_features, graph.edge_features):
        args = (history, force) if features == graph.node_features else (history,)
        full = features(*args)
        for name, value in full.items():
            assert list(features(*args, [name])) == [name]
            torch.testing.assert_close(features(*args, [name])[name], value, rtol=0, atol=0)
        assert features(*args, []) == {}


def test_mlp_runs_relu_in_place_and_copies_nothing_in_backward():
    """On 3-D inputs, as the graphs feed it: gradients equal those of the plain layers
    with out-of-place ReLUs, backward clones or copies no activation, and each ReLU
    writes over its linear layer's output, with and without autograd."""
    from torch.utils._python_dispatch import TorchDispatchMode

    from src.models.mlp import mlp

    class Copies(TorchDispatchMode):
        def __init__(self) -> None:
            super().__init__()
            self.sizes: list[int] = []
            self.relu_in_place = 0

        def __torch_dispatch__(self, func, types, args=(), kwargs=None):
            if func in (torch.ops.aten.clone.default, torch.ops.aten.copy_.default):
                self.sizes.append(args[0].numel())
            self.relu_in_place += func is torch.ops.aten.relu_.default
            return func(*args, **(kwargs or {}))

    torch.manual_seed(0)
    net = mlp(5, 64, 2, 3)
    plain = torch.nn.Sequential(*[torch.nn.ReLU() if isinstance(m, torch.nn.ReLU) else m for m in net])
    x = torch.randn(4, 50, 5, requires_grad=True)
    with Copies() as forward:
        out = net(x)
    with Copies() as backward:
        out.sum().backward()
    assert forward.relu_in_place == 2
    assert not [n for n in backward.sizes if n >= 4 * 50 * 64]  # no activation-sized clone or copy
    grads = [p.grad.clone() for p in [*net.parameters(), x]]
    net.zero_grad()
    x.grad = None
    reference = plain(x)
    reference.sum().backward()
    torch.testing.assert_close(out, reference, rtol=0, atol=0)
    for ours, theirs in zip(grads, [p.grad for p in [*plain.parameters(), x]]):
        torch.testing.assert_close(ours, theirs, rtol=0, atol=0)
    with torch.no_grad(), Copies() as inference:
        torch.testing.assert_close(net(x), plain(x), rtol=0, atol=0)
    assert inference.relu_in_place == 2


def test_frame_columns_are_the_named_features_columns_of_the_edge_input():
    from src.common.errors import ConfigError
    from src.models.module import frame_columns

    sizes = {"prev_chord": 3, "chord": 3, "other": 2}
    assert frame_columns({"chord": [0, 1]}, ["prev_chord", "chord"], sizes) == [3, 4]
    assert frame_columns({"other": None, "prev_chord": [2]}, ["other", "chord", "prev_chord"], sizes) == [0, 1, 7]
    with pytest.raises(ConfigError, match=r"model.features.frame names \['chord'\], which are not among"):
        frame_columns({"chord": None}, ["prev_chord"], sizes)
    with pytest.raises(ConfigError, match=r"model.features.frame.chord=\[3\]: chord has channels 0 to 2"):
        frame_columns({"chord": [3]}, ["chord"], sizes)
