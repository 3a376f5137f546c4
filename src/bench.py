"""Benchmarks that print the figures the issues ask for and keep them in results/bench/.

    python -m src.bench generate [data=elastic_beam] [scale=paper] [other overrides]
    python -m src.bench train [--iterations 20] [model=piers] [data=elastic_beam] [scale=default]
    python -m src.bench rollout [model=piers] [data=plate] [scale=default]

``generate`` makes every split of a scene in a scratch folder (the cache is never
used) and reports trajectory-steps per second. ``train`` times training iterations
of a model at a scene's configuration and sets the achieved FLOP rate (FLOPs of the
dense matrix products each iteration runs, forward and backward) beside the fp32
matrix-multiply rate of the same machine, measured in the same run, and the rate the
same products reach alone. ``rollout`` times a model's batched rollout
of the test split beside the reference solver making the same steps.

``--device cuda`` runs the models' benchmarks (train, rollout, scaling) on the GPU, the
peak being that GPU's fp32 matrix-multiply rate; the solver stays on the CPU, where
it runs. Rows are kept per device.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import torch
from omegaconf import DictConfig, OmegaConf, open_dict
from torch.utils.flop_counter import FlopCounterMode, flop_registry

from src.common import provenance
from src.common.atomic import write_text
from src.common.errors import ConfigError
from src.data.store import ensure_split
from src.data.trajectories import FIRST_START
from src.harness.cli import positive_int, user_errors
from src.harness.config import CONFIG_ERRORS, compose, one_line
from src.models import dense
from src.reports.bench import read_bench_csv, write_bench_summary


def bench_generate(overrides: list[str], options: argparse.Namespace) -> pd.DataFrame:
    cfg = compose("generate", ["data=elastic_beam", "scale=paper", *overrides])
    rows = []
    with tempfile.TemporaryDirectory() as scratch:
        with open_dict(cfg):
            cfg.paths.data_dir = scratch
        for split in cfg.data.splits:
            start = time.perf_counter()
            ensure_split(cfg.data, split, cfg.paths.data_dir)
            seconds = time.perf_counter() - start
            n = int(cfg.data.splits[split].trajectories)
            rows.append({"split": split, "trajectories": n, "seconds": seconds})
    table = pd.DataFrame(rows)
    steps = int(cfg.data.steps)
    table["steps"] = steps
    table["traj_steps_per_s"] = table.trajectories * steps / table.seconds
    total = table[["trajectories", "seconds"]].sum()
    print(f"generate {cfg.data.name} ({cfg.scale.name} scale), {steps} steps per trajectory")
    print(table.to_string(index=False, float_format=lambda v: f"{v:,.1f}"))
    rate = total.trajectories * steps / total.seconds
    print(f"total: {int(total.trajectories)} trajectories in {total.seconds:.1f} s = {rate:,.0f} trajectory-steps/s")
    return pd.DataFrame(
        [
            {
                "scene": cfg.data.name,
                "scale": cfg.scale.name,
                "trajectories": int(total.trajectories),
                "steps": steps,
                "seconds": round(float(total.seconds), 2),
                "traj_steps_per_s": round(float(rate)),
                **provenance_columns("generate", overrides, torch.device("cpu"), options),  # the solvers run on the CPU
            }
        ]
    )


def bench_device(name: str) -> torch.device:
    try:
        device = torch.device(name)
    except RuntimeError:
        device = None
    if device is None or device.type not in ("cpu", "cuda"):
        raise ConfigError(f"--device {name}: the benchmarks run on cpu or cuda (cuda:<index> for one of several)")
    if device.type == "cuda" and not torch.cuda.is_available():
        raise ConfigError(f"--device {name}: this torch ({torch.__version__}) sees no CUDA device")
    return device


def device_name(device: torch.device) -> str:
    return torch.cuda.get_device_name(device) if device.type == "cuda" else "cpu"


PEAK_SIZE = {"cpu": 2048, "cuda": 8192}  # square products that reach each kind of device's rate


def matmul_rate(device: torch.device, repeats: int = 10) -> float:
    """Best fp32 matrix-multiply rate in FLOP/s: the practical peak of the device (a
    GPU's true fp32 rate: TF32 is off, torch's default, and so are the models' products),
    the faster of torch's product and the networks' (``dense.linear``: oneDNN on the CPU,
    twice MKL's rate on an AMD EPYC)."""
    size = PEAK_SIZE[device.type]
    a, b = torch.randn(size, size, device=device), torch.randn(size, size, device=device)
    best = min(best_seconds(lambda: a @ b, lambda: dense.linear(a, b), repeats=repeats))
    return 2 * size**3 / best


class MatmulFlops(FlopCounterMode):
    """torch's FLOP counter (2 m k n per matrix product, forward and backward) over the
    dense products only, also counting how often each product signature (operation,
    operand shapes and strides) ran, for ``products_alone_seconds``. Products with a
    sparse operand (the graphs' gathers and sums) are data movement, not layer
    arithmetic, and count nothing (the library would count them as dense)."""

    PRODUCTS = {
        **{op: flop_registry[op] for op in (torch.ops.aten.mm, torch.ops.aten.addmm, torch.ops.aten.bmm,
                                            torch.ops.aten.baddbmm)},
        torch.ops.mkldnn._linear_pointwise: lambda rows, weight, *_, **__: 2 * rows.numel() * weight.shape[0],
    }

    def __init__(self) -> None:
        self.signatures: Counter = Counter()
        super().__init__(display=False, custom_mapping={op: self._dense_only(op) for op in self.PRODUCTS})

    def _dense_only(self, op):
        formula = self.PRODUCTS[op]

        def count(*args, out_val=None, **kwargs) -> int:
            if any(isinstance(t, torch.Tensor) and t.layout != torch.strided for t in args):
                return 0
            self.signatures[op, tuple(map(_signature, args))] += 1
            return formula(*args, out_val=out_val, **kwargs)

        count._get_raw = True  # FlopCounterMode passes the tensors, not only their shapes
        return count

    @property
    def total(self) -> int:
        return self.get_total_flops()

    def products_alone_seconds(self, device: torch.device, repeats: int = 3) -> float:
        """Wall time of the recorded products replayed alone, on operands of the same
        shapes and strides reused across calls (warm in cache): what the iteration would
        take if everything but its products were free, an upper bound on its rate."""
        calls = [
            (func, [_operand(arg, device) for arg in args], count) for (func, args), count in self.signatures.items()
        ]

        def replay() -> None:
            for func, operands, count in calls:
                for _ in range(count):
                    func(*operands)

        return best_seconds(replay, repeats=repeats)[0]


class _Operand(tuple):
    """A product's tensor argument as its (shape, stride, dtype)."""


def _signature(arg: Any) -> Any:
    """A product's argument as a hashable key: a tensor's layout, a list as a tuple
    (oneDNN's arguments include an empty list), anything else as it is."""
    if isinstance(arg, torch.Tensor):
        return _Operand((arg.shape, arg.stride(), arg.dtype))
    return tuple(arg) if isinstance(arg, list) else arg


def _operand(arg: Any, device: torch.device) -> Any:
    """A stand-in for a recorded argument: random values of a tensor's layout."""
    if isinstance(arg, _Operand):
        return _strided_randn(*arg, device)
    return list(arg) if isinstance(arg, tuple) else arg


def _strided_randn(shape: torch.Size, stride: tuple[int, ...], dtype: torch.dtype, device: torch.device):
    size = 1 + sum((n - 1) * d for n, d in zip(shape, stride)) if all(shape) else 0
    return torch.randn(size, dtype=dtype, device=device).as_strided(shape, stride)


def untrained_model(defaults: list[str], overrides: list[str], device: torch.device, cfg: DictConfig | None = None):
    """A run config, its data module and an untrained model with the scene's statistics
    on ``device``: weights do not change what a step costs. ``cfg`` replaces the composed config."""
    from src.data.datamodule import TrajectoryDataModule
    from src.harness.build import build_module, check_combination, check_values

    cfg = cfg or run_config(defaults, overrides)
    check_combination(cfg)
    check_values(cfg)
    dm = TrajectoryDataModule(
        cfg.data, cfg.paths.data_dir, int(cfg.model.window), int(cfg.train.stride), int(cfg.model.batch_size), ["test"]
    )
    dm.prepare_data()
    dm.setup()
    module = build_module(cfg, dm)
    module.attach(dm.graph, dm.statistics)
    return cfg, dm, module.to(device)


def run_config(defaults: list[str], overrides: list[str]) -> DictConfig:
    return compose("run", [*defaults, "scale=default", "paths.output_dir=.", *overrides])


def best_seconds(*runs, repeats: int = 3) -> list[float]:
    """The shortest wall time of each of ``runs`` over ``repeats`` rounds, the runs taking
    turns within a round (``interleaved_seconds``)."""
    return [min(seconds) for seconds in interleaved_seconds(dict(enumerate(runs)), repeats, 1).values()]


def interleaved_seconds(runs: dict[str, Any], rounds: int, number: int) -> dict[str, list[float]]:
    """Seconds per call of each of ``runs`` (``torch.utils.benchmark.Timer``, ``number``
    calls a measurement), the runs taking turns in each of ``rounds`` rounds, so that a
    shared machine's slow spells fall on all of them alike. On the caller's threads: the
    Timer's own default is one."""
    from torch.utils.benchmark import Timer

    threads = torch.get_num_threads()
    timers = {name: Timer(stmt="run()", globals={"run": run}, num_threads=threads) for name, run in runs.items()}
    for run in runs.values():  # warm-up: kernels built, caches filled
        run()
    seconds: dict[str, list[float]] = {name: [] for name in runs}
    for _ in range(rounds):
        for name, timer in timers.items():
            seconds[name].append(timer.timeit(number).mean)
    return seconds


def provenance_columns(
    bench: str, overrides: list[str], device: torch.device, options: argparse.Namespace | None = None
) -> dict[str, object]:
    """Where a row came from; its command with the options given on the command line
    (``options.flags``, set by ``main``)."""
    flags = list(getattr(options, "flags", []))
    return {
        "device": device_name(device),
        "threads": torch.get_num_threads(),
        "torch": torch.__version__,
        "command": f"python -m src.bench {bench} " + " ".join([*flags, *overrides, *_device_flag(device)]),
        "commit": provenance.git_commit(),
        "machine": provenance.machine(),
        "allocator": provenance.allocator(),
        "date": provenance.now(),
    }


def _device_flag(device: torch.device) -> list[str]:
    return [] if device.type == "cpu" else [f"--device {device}"]


def bench_train(overrides: list[str], options: argparse.Namespace) -> pd.DataFrame:
    device = options.device
    cfg, dm, module = untrained_model(["model=piers", "data=elastic_beam"], overrides, device)
    peak = matmul_rate(device)
    timing = train_step_timing(module, dm, options.iterations)
    peak = max(peak, matmul_rate(device))
    batch_size, window = timing["batch"], timing["window"]
    per_iteration = timing["seconds_per_iteration"]
    products_alone = timing["products"].products_alone_seconds(device)
    achieved = timing["products"].total / per_iteration
    alone = timing["products"].total / products_alone
    share = products_alone / per_iteration
    print(
        f"train {cfg.model.name} on {cfg.data.name} ({cfg.scale.name} scale): batch "
        f"{batch_size} x window {window}, {options.iterations} iterations"
    )
    print(
        f"  {batch_size * window / per_iteration:,.0f} window-steps/s, {achieved / 1e9:.1f} GFLOP/s achieved; "
        f"fp32 matmul {peak / 1e9:.1f} GFLOP/s; fraction {achieved / peak:.1%} ({_where(device)})\n"
        f"  the same products alone: {alone / 1e9:.1f} GFLOP/s ({alone / peak:.1%} of the peak), "
        f"{share:.0%} of the iteration's time"
    )
    return pd.DataFrame(
        [
            {
                "scene": cfg.data.name,
                "scale": cfg.scale.name,
                "model": cfg.model.name,
                "batch": batch_size,
                "window": window,
                "window_steps_per_s": round(batch_size * window / per_iteration),
                "gflops_achieved": round(achieved / 1e9, 2),
                "gflops_matmul_peak": round(peak / 1e9, 2),
                "fraction_of_peak": round(achieved / peak, 4),
                "products_alone_fraction": round(alone / peak, 4),
                "products_share_of_time": round(share, 4),
                **provenance_columns("train", overrides, device, options),
            }
        ]
    )


def train_step_timing(module, dm, iterations: int, repeats: int = 3) -> dict[str, Any]:
    """The best wall time per training iteration (forward, backward, Adam) on one batch,
    the matrix products one iteration runs (``MatmulFlops``) and the batch's shape."""
    opt = torch.optim.Adam(module.parameters(), lr=1e-4)
    batch = {k: v.to(module.device) for k, v in next(iter(dm.train_dataloader())).items()}

    def step() -> None:
        loss = module.window_loss(batch, train=True)["loss"]
        opt.zero_grad()
        loss.backward()
        opt.step()

    with MatmulFlops() as flops:
        step()  # also the warm-up
    [seconds] = best_seconds(lambda: [step() for _ in range(iterations)], repeats=repeats)
    return {
        "seconds_per_iteration": seconds / iterations,
        "products": flops,
        "batch": batch["displacement"].shape[0],
        "window": batch["displacement"].shape[1] - 3,
    }


def bench_rollout(overrides: list[str], options: argparse.Namespace) -> pd.DataFrame:
    """Simulated trajectory-steps per second of a model's batched rollout over the test
    split (the longest report horizon from step 2), beside the reference solver
    integrating the same trajectories for the same steps, the two timed in turns (best of
    three each). Weights do not change the cost,
    so an untrained model with the scene's statistics is timed."""
    from src.models.rollout import rollout
    from src.scenes import scene_module

    device = options.device
    cfg, dm, module = untrained_model(["model=piers", "data=plate"], overrides, device)
    module.eval()
    horizon = max(int(h) for h in cfg.eval.horizons)
    windows = dm.trajectories("test").windows([FIRST_START], horizon).to(device)
    trajectories = windows.displacement.shape[0]
    solve = scene_module(cfg.data.scene).solve_seconds
    solver_seconds: list[float] = []  # the solver times its own integration, its setup left out
    seconds, _ = best_seconds(
        lambda: rollout(module, windows, start=FIRST_START, steps=horizon),
        lambda: solver_seconds.append(solve(cfg.data, "test", horizon + 3)),
    )
    solver = min(solver_seconds)
    model_rate, solver_rate = trajectories * horizon / seconds, trajectories * (horizon + 3) / solver
    print(
        f"rollout {cfg.model.name} on {cfg.data.name} ({cfg.scale.name} scale): {trajectories} trajectories x "
        f"{horizon} steps\n  model {model_rate:,.0f} trajectory-steps/s, solver {solver_rate:,.0f}: "
        f"{model_rate / solver_rate:.1f} x ({_where(device)})"
    )
    return pd.DataFrame(
        [
            {
                "scene": cfg.data.name,
                "scale": cfg.scale.name,
                "model": cfg.model.name,
                "trajectories": trajectories,
                "steps": horizon,
                "model_steps_per_s": round(model_rate, 1),
                "solver_steps_per_s": round(solver_rate, 1),
                "speedup": round(model_rate / solver_rate, 2),
                **provenance_columns("rollout", overrides, device, options),
            }
        ]
    )


def synthetic_splits(data: DictConfig, data_dir: str) -> None:
    """Every split of ``data`` as random motions of the right shapes, where ``load_split``
    finds them: a learned model's step costs the same on any values, and the solver could
    not make data on a 10^4-node mesh in a benchmark's time."""
    from src.data.h5 import SplitPlan, write_split
    from src.data.store import split_attrs, split_path
    from src.scenes import scene_module

    scene = scene_module(data.scene)
    static = scene.static_fields(scene.build_model(data))
    sizes = {"node": len(static["reference_position"]), "cell": len(static["cells"]), "time": int(data.steps)}
    attrs = {
        "dt": float(data.dt),
        "gravity": OmegaConf.to_container(data, resolve=True)["gravity"],
        "synthetic": "random motions of the right shapes, for timing only",
    }
    rng = np.random.default_rng(0)
    for split, spec in data.splits.items():
        n = int(spec.trajectories)
        arrays = {
            name: SYNTHETIC_AMPLITUDE * rng.standard_normal([n if d == "trajectory" else sizes.get(d, d) for d in dims])
            for name, (dims, *_) in scene.SCHEMA.items()
            if name not in static
        }
        plan = SplitPlan(n, sizes["time"], static, attrs, [(0, arrays)])
        write_split(split_path(data, split, data_dir), plan, scene.SCHEMA, split_attrs(data, split, attrs), 0.0)


SYNTHETIC_AMPLITUDE = 1e-3  # of the random fields: any finite value costs the same


def bench_scaling(overrides: list[str], options: argparse.Namespace) -> pd.DataFrame:
    """Cost per trajectory-step against the number of nodes, for the solver (timed
    substeps x the substeps its stable limit demands) and each model (a batched rollout
    and a training iteration on synthetic data of the mesh's size), with the growth
    exponent fitted over the sizes."""
    from src.models.rollout import rollout
    from src.physics.transfer import parametric_coordinates
    from src.scenes import resized, scene_module

    horizon = options.steps
    base = run_config(["data=plate"], overrides).data
    scene = scene_module(base.scene)
    if not hasattr(scene, "substep_cost"):
        raise ConfigError(f"data={base.name}: scaling runs on the mesh scenes, whose solver times its substeps")
    reference = scene.build_model(base).reference
    dims = parametric_coordinates(reference).shape[1]  # nodes grow as the divisions to this power
    rows = []
    for target in options.nodes:
        data = resized(base, (target / len(reference)) ** (1.0 / dims))
        nodes = len(scene.build_model(data).mass)
        seconds, substeps = scene.substep_cost(data, int(base.splits.test.trajectories), options.substeps)
        rows.append({"method": "solver", "nodes": nodes, "substeps": substeps,
                     "rollout_seconds_per_step": seconds * substeps, "train_seconds_per_window_step": None})
        print(f"{data.name} {nodes} nodes: solver {seconds * substeps:.3g} s per trajectory-step ({substeps} substeps)")
        mesh = [f"data.{k}={json.dumps(_plain(data, k))}" for k in data.resolution]
        splits = ["data.splits.train.trajectories=2", "data.splits.valid.trajectories=1"]
        with tempfile.TemporaryDirectory() as scratch:
            for model in options.models:
                cfg = run_config([f"data={base.name}", f"model={model}"],
                                 [*overrides, *mesh, *splits, f"paths.data_dir={scratch}"])
                with open_dict(cfg):  # trajectories only as long as the timed steps need
                    cfg.data.steps = max(horizon, int(cfg.model.window)) + 3
                    cfg.eval.horizons = [horizon]
                synthetic_splits(cfg.data, scratch)
                cfg, dm, module = untrained_model([], [], options.device, cfg)
                train = train_step_timing(module, dm, 1, options.repeats)
                window_steps = train["batch"] * train["window"]
                module.eval()
                windows = dm.trajectories("test").windows([FIRST_START], horizon).to(options.device)
                [run] = best_seconds(
                    lambda: rollout(module, windows, start=FIRST_START, steps=horizon), repeats=options.repeats)
                rows.append({
                    "method": model,
                    "nodes": nodes,
                    "substeps": None,
                    "rollout_seconds_per_step": run / (horizon * windows.displacement.shape[0]),
                    "train_seconds_per_window_step": train["seconds_per_iteration"] / window_steps,
                })
                print(f"  {model}: rollout {rows[-1]['rollout_seconds_per_step']:.3g} s, "
                      f"training {rows[-1]['train_seconds_per_window_step']:.3g} s per trajectory-step")
    table = pd.DataFrame(rows)
    for slope, cost in (("exponent", "rollout_seconds_per_step"), ("train_exponent", "train_seconds_per_window_step")):
        table[slope] = table.groupby("method")[cost].transform(lambda c: growth_exponent(table.nodes[c.index], c))
    for method, group in table.groupby("method", sort=False):
        print(f"{method}: cost per step ~ nodes^{group.exponent.iloc[0]:.2f}"
              + (f", training ~ nodes^{group.train_exponent.iloc[0]:.2f}" if method != "solver" else ""))
    table.insert(0, "scene", str(base.name))
    table.insert(1, "scale", "default")
    for key, value in provenance_columns("scaling", overrides, options.device, options).items():
        table[key] = value
    return table


def _where(device: torch.device) -> str:
    return f"threads {torch.get_num_threads()}" if device.type == "cpu" else device_name(device)


def _plain(cfg: DictConfig, key: str):
    value = OmegaConf.select(cfg, key)
    return OmegaConf.to_container(value) if OmegaConf.is_list(value) else value


def growth_exponent(nodes: pd.Series, cost: pd.Series) -> float:
    """Slope of log cost against log nodes, least squares over the sizes."""
    ok = cost.notna() & (cost > 0)
    if ok.sum() < 2:
        return float("nan")
    return float(np.polyfit(np.log(nodes[ok].astype(float)), np.log(cost[ok].astype(float)), 1)[0])


IMPLEMENTATIONS = ("ours", "plain", "pyg")  # our networks, and their peers (src/peers/)
# Piers also runs with its GRU on the other path than the config's (``model.net.fused_gru``):
# whether the fused kernel should be on for a scene is read off this row.
OTHER_GRU_PATH = {True: "ours_unfused", False: "ours_fused"}


def gru_paths(net) -> dict[str, bool | None]:
    """The implementations of ``net`` by its GRU path (``fused``): ours as configured and,
    for a network with an ``EdgeGRU``, ours on the other path; None: no GRU."""
    gru = getattr(net, "gru", None)
    if gru is None:
        return {"ours": None}
    return {"ours": gru.fused, OTHER_GRU_PATH[gru.fused]: not gru.fused}


def peak_memory_bytes(run) -> int:
    """The most tensor memory ``run()`` holds at once beyond what it started with: on the CPU
    from the profiler's allocation events (each alloc and free, in time order), on CUDA the
    caching allocator's peak."""
    if torch.cuda.is_available() and torch.cuda.is_initialized():
        torch.cuda.reset_peak_memory_stats()
        before = torch.cuda.memory_allocated()
        run()
        return torch.cuda.max_memory_allocated() - before
    from torch.profiler import ProfilerActivity, profile

    with profile(activities=[ProfilerActivity.CPU], profile_memory=True) as prof:
        run()
    events = sorted((e for e in prof.profiler.kineto_results.events() if e.name() == "[memory]"),
                    key=lambda e: e.start_ns())
    live = peak = 0
    for event in events:
        live += event.nbytes()
        peak = max(peak, live)
    return peak


def bench_peers(overrides: list[str], options: argparse.Namespace) -> pd.DataFrame:
    """Our networks against the same networks written in plain PyTorch and in PyTorch
    Geometric (src/peers/, the same weights): a training iteration (forward, backward,
    Adam on one batch) and a batched rollout step over the test windows, timed in turns
    (median and spread over the rounds) with the same sizes, batches and threads, and
    each one's peak memory."""
    from src.models.rollout import rollout
    from src.peers import peer_of

    device = options.device
    rows = []
    for model in options.models:
        cfg, dm, module = untrained_model([f"model={model}", "data=elastic_beam"], overrides, device)
        fused = gru_paths(module.net)
        nets = {**{name: module.net for name in fused}, **{kind: peer_of(module, kind) for kind in IMPLEMENTATIONS[1:]}}
        optimisers = {name: torch.optim.Adam(net.parameters(), lr=1e-4) for name, net in nets.items()}
        batch = {k: v.to(device) for k, v in next(iter(dm.train_dataloader())).items()}
        windows = dm.trajectories("test").windows([FIRST_START], options.steps).to(device)

        def use(name: str) -> None:
            module.net = nets[name]
            if fused.get(name) is not None:
                module.net.gru.fused = fused[name]

        def train(name: str) -> None:
            use(name)
            loss = module.window_loss(batch, train=True)["loss"]
            optimisers[name].zero_grad()
            loss.backward()
            optimisers[name].step()

        def roll(name: str) -> None:
            use(name)
            rollout(module, windows, start=FIRST_START, steps=options.steps)

        for task, fn, per in (("train", train, 1), ("rollout", roll, options.steps * windows.displacement.shape[0])):
            runs = {name: (lambda name=name: fn(name)) for name in nets}
            seconds = interleaved_seconds(runs, options.repeats, number=1)
            memory = {name: peak_memory_bytes(run) for name, run in runs.items()}
            ours = float(np.median(seconds["ours"]))
            for name, values in seconds.items():
                median = float(np.median(values))
                rows.append({
                    "scene": cfg.data.name, "scale": cfg.scale.name, "model": cfg.model.name, "task": task,
                    "implementation": name, "seconds": median / per,
                    "spread": (float(np.max(values)) - float(np.min(values))) / per, "rounds": len(values),
                    "peak_mb": round(memory[name] / 2**20, 1), "ratio_to_ours": round(median / ours, 3),
                    "unit": "per iteration" if task == "train" else "per trajectory-step",
                    **provenance_columns("peers", overrides, device, options),
                })
                print(f"{cfg.model.name} on {cfg.data.name}, {task}, {name}: {median / per:.4g} s {rows[-1]['unit']} "
                      f"({median / ours:.2f} x ours), peak {rows[-1]['peak_mb']} MB")
    return pd.DataFrame(rows)


def first_reached(curve: list[Any], fraction: float) -> Any | None:
    """The first point of a logged curve (TensorBoard scalar events) at or below ``fraction``."""
    return next((point for point in curve if point.value <= fraction), None)


PLAIN_PEERS = {"piers": "src.peers.plain.PlainPiers", "baseline1": "src.peers.plain.PlainEncodeProcessDecode"}
QUALITY_CURVE = "val/one_step_vs_zero_acceleration"  # logged at every validation (src/models/module.py)


def bench_quality(overrides: list[str], options: argparse.Namespace) -> pd.DataFrame:
    """Time to quality: the wall time from the start of a run until its validation one-step
    RMSE first falls to each of the scene's fractions (conf/bench.yaml) of the
    zero-acceleration predictor's, for each model trained by the harness as it is and with
    its network swapped for the plain-PyTorch peer (the same recipe, data, seed and
    validations). Resolution: one validation (``train.val_every`` steps)."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    from src.run import train_and_evaluate

    thresholds = list(OmegaConf.load(provenance.ROOT / "conf" / "bench.yaml").targets.quality.get(
        run_config(["data=elastic_beam"], overrides).data.name, [0.5]))
    rows = []
    for model in options.models:
        for implementation in ("ours", "plain"):
            swap = [f"model.net._target_={PLAIN_PEERS[model]}"] if implementation == "plain" else []
            with tempfile.TemporaryDirectory() as out:
                where = f"paths.output_dir={out}"
                cfg = run_config([f"model={model}", "data=elastic_beam"], [*overrides, *swap, where])
                started = time.time()
                metrics = train_and_evaluate(cfg)
                events = EventAccumulator(str(Path(out) / "tensorboard"), size_guidance={"scalars": 0})
                events.Reload()
                curve = events.Scalars(QUALITY_CURVE)
            row = {"scene": cfg.data.name, "scale": cfg.scale.name, "model": cfg.model.name,
                   "implementation": implementation, "train_seconds": round(metrics["train_seconds"], 1),
                   "final_ratio": round(curve[-1].value, 4), "test_one_step_vs_zero": round(
                       metrics["one_step_rmse"] / metrics["reference"]["one_step_rmse"], 4)}
            for fraction in thresholds:
                reached = first_reached(curve, fraction)
                row[f"seconds_to_{fraction:g}"] = None if reached is None else round(reached.wall_time - started, 1)
                row[f"steps_to_{fraction:g}"] = None if reached is None else reached.step
            rows.append({**row, **provenance_columns("quality", overrides, options.device, options)})
            print(f"{model} ({implementation}) on {cfg.data.name}: " + ", ".join(
                f"{f:g} x zero acceleration after {row[f'seconds_to_{f:g}']} s" for f in thresholds)
                + f"; at the end {row['final_ratio']:.3f} x (test {row['test_one_step_vs_zero']:.3f} x)")
    return pd.DataFrame(rows)


BENCHES = {
    "generate": (bench_generate, "generate.csv"),
    "train": (bench_train, "train.csv"),
    "rollout": (bench_rollout, "rollout.csv"),
    "scaling": (bench_scaling, "scaling.csv"),
    "peers": (bench_peers, "peers.csv"),
    "quality": (bench_quality, "quality.csv"),
}


def record(name: str, rows: pd.DataFrame, results_dir: Path) -> Path:
    """Replace this benchmark's rows for the same scene, scale, model and device, keep the others."""
    path = results_dir / "bench" / name
    if path.exists():
        old = read_bench_csv(path)
        keys = [k for k in ("scene", "scale", "model", "task", "implementation", "device") if k in rows.columns]
        keep = ~old.set_index(keys).index.isin(rows.set_index(keys).index)
        rows = pd.concat([old[keep], rows], ignore_index=True)
    write_text(path, rows.to_csv(index=False))
    return path


def positive_ints(text: str) -> list[int]:
    return [positive_int(v) for v in text.split(",")]


@user_errors
def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m src.bench", description="benchmarks; see the module docstring")
    parser.add_argument("bench", choices=sorted(BENCHES))
    parser.add_argument("--iterations", type=positive_int, default=20, help="timed training iterations (train)")
    parser.add_argument("--nodes", type=positive_ints, default=[100, 300, 1000, 3000, 10000],
                        help="about these many mesh nodes (scaling: the default mesh's divisions, scaled)")
    parser.add_argument("--models", type=lambda v: v.split(","), default=["piers", "baseline1"], help="scaling, peers")
    parser.add_argument("--steps", type=positive_int, default=10, help="timed rollout steps per trajectory (scaling, "
                        "peers)")
    parser.add_argument("--substeps", type=positive_int, default=20, help="timed solver substeps (scaling)")
    parser.add_argument("--repeats", type=positive_int, default=2, help="best of this many timings (scaling); "
                        "rounds of timings (peers)")
    parser.add_argument("--device", type=bench_device, default="cpu", help="cpu or cuda (train, rollout, scaling)")
    parser.add_argument("--results", type=Path, default=provenance.ROOT / "results", help="writes <results>/bench/")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides such as data=elastic_beam")
    options = parser.parse_intermixed_args(argv)
    # the options that differ from their defaults, for the rows' command (--device has its own)
    options.flags = [f"--{key} {','.join(map(str, value)) if isinstance(value, list) else value}"
                     for key, value in vars(options).items()
                     if key not in ("bench", "overrides", "device") and value != parser.get_default(key)]
    fn, filename = BENCHES[options.bench]
    try:
        rows = fn(options.overrides, options)
    except CONFIG_ERRORS as exc:  # a network refusing its arguments when instantiated
        raise ConfigError(one_line(exc)) from None
    print(f"written to {record(filename, rows, options.results)}")
    print(f"summary: {write_bench_summary(options.results / 'bench')}")


if __name__ == "__main__":
    main()
