"""The benchmark commands run and report their figures (timings are not asserted)."""

from __future__ import annotations

import ctypes.util
import os
import subprocess
import sys

import pandas as pd
import pytest
import torch

import src.bench
from src.common.provenance import ROOT, allocator
from tests.conftest import invoke


def bench(out, *args: str) -> subprocess.CompletedProcess:
    """``python -m src.bench ARGS --results OUT``, which must succeed."""
    done = subprocess.run(
        [sys.executable, "-m", "src.bench", *args, "--results", str(out)], cwd=ROOT, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr[-2000:]
    return done


def test_train_benchmark_reports_throughput_against_the_matmul_peak(tmp_path):
    out = tmp_path / "results"
    done = bench(out, "train", "--iterations", "2", "scale=tiny", f"paths.data_dir={tmp_path / 'data'}")
    assert "window-steps/s" in done.stdout and "fraction" in done.stdout
    row = pd.read_csv(out / "bench" / "train.csv").iloc[0]
    assert row["gflops_matmul_peak"] > 0 and 0 < row["fraction_of_peak"] < 1.5
    # the same products' time alone over the iteration's; not asserted below 1, which is
    # timing (a loaded machine's replay can take longer than the iteration did)
    assert row["products_share_of_time"] > 0 and row["products_alone_fraction"] > 0
    assert row["products_share_of_time"] == pytest.approx(
        row["fraction_of_peak"] / row["products_alone_fraction"], rel=0.01, abs=1e-3)
    assert row["allocator"] == allocator()  # the bench inherits this process's environment, LD_PRELOAD included


JEMALLOC = ctypes.util.find_library("jemalloc")


@pytest.mark.skipif(JEMALLOC is None, reason="libjemalloc is not installed")
def test_a_preloaded_allocator_is_named_in_the_provenance():
    env = {**os.environ, "LD_PRELOAD": JEMALLOC}
    code = "from src.common.provenance import allocator; print(allocator())"
    run = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True)
    assert run.stdout.split() == ["jemalloc"], run.stderr


def test_generate_benchmark_reports_the_rate(tmp_path):
    out = tmp_path / "results"
    done = bench(out, "generate", "scale=tiny")
    assert "trajectory-steps/s" in done.stdout
    assert pd.read_csv(out / "bench" / "generate.csv").iloc[0]["trajectories"] == 10


def test_rollout_benchmark_sets_the_model_beside_the_solver(tmp_path):
    out = tmp_path / "results"
    done = bench(out, "rollout", "scale=tiny", "model=baseline1", f"paths.data_dir={tmp_path / 'data'}")
    assert "trajectory-steps/s" in done.stdout and "solver" in done.stdout
    row = pd.read_csv(out / "bench" / "rollout.csv").iloc[0]
    assert (row["scene"], row["model"], row["steps"]) == ("plate", "baseline1", 30)
    assert row["model_steps_per_s"] > 0 and row["solver_steps_per_s"] > 0
    assert row["speedup"] == pytest.approx(row["model_steps_per_s"] / row["solver_steps_per_s"], rel=0.02, abs=0.01)


def test_scaling_benchmark_fits_growth_exponents_over_mesh_sizes(tmp_path):
    out = tmp_path / "results"
    done = bench(out, "scaling", "data=cloth", "--nodes", "40,153,600", "--models", "piers", "--steps", "3",
                 "--substeps", "2", "--repeats", "1")
    rows = pd.read_csv(out / "bench" / "scaling.csv")
    assert list(rows.method) == ["solver", "piers"] * 3
    nodes = rows[rows.method == "solver"].nodes.tolist()
    assert nodes == sorted(nodes) and nodes[1] == 153  # the default flag
    assert (rows.rollout_seconds_per_step > 0).all()
    assert (rows[rows.method == "piers"].train_seconds_per_window_step > 0).all()
    assert rows.exponent.notna().all() and "piers: cost per step ~ nodes^" in done.stdout
    assert (out / "bench" / "scaling_cloth.png").read_bytes().startswith(b"\x89PNG")
    summary = (out / "bench" / "README.md").read_text()
    assert "## Scaling with mesh size" in summary and "nodes^1" in summary


def test_matrix_free_highest_frequency_and_substeps_match_the_dense_analysis():
    from src.physics.modal import highest_frequency
    from src.scenes import plate
    from tests.conftest import compose_config

    data = compose_config("generate", ["data=plate", "scale=tiny"]).data
    dense = plate.setup(data)
    omega = highest_frequency(dense.model, float(data.solver.fd_step))
    assert omega == pytest.approx(dense.frequencies.max(), rel=1e-6)
    seconds, substeps = plate.substep_cost(data, batch=2, timed=2)
    assert seconds > 0 and substeps == dense.substeps


def test_flops_are_counted_from_dense_products_only():
    import torch

    from src.bench import MatmulFlops
    from src.models.incidence import EdgeIndex

    layer = torch.nn.Linear(8, 16)
    x = torch.randn(10, 8, requires_grad=True)
    with MatmulFlops() as flops:
        layer(x).sum().backward()
    assert flops.total == 3 * 2 * 10 * 8 * 16  # forward, input and weight gradients
    # the networks' layers, whose large products go to oneDNN (src/models/dense.py)
    from src.models.dense import MIN_PRODUCTS, Linear

    rows = MIN_PRODUCTS // (8 * 16) + 1
    x = torch.randn(rows, 8, requires_grad=True)
    with MatmulFlops() as flops:
        Linear(8, 16)(x).sum().backward()
    assert flops.total == 3 * 2 * rows * 8 * 16
    assert any(op == torch.ops.mkldnn._linear_pointwise for op, _ in flops.signatures) or not \
        torch.backends.mkldnn.is_available()
    flops.products_alone_seconds(torch.device("cpu"), repeats=1)  # replays oneDNN's calls with their arguments
    edges = EdgeIndex(torch.tensor([0, 1, 2]), torch.tensor([1, 2, 0]), 3)
    with MatmulFlops() as flops:
        edges.aggregate(torch.randn(4, 3, 5, requires_grad=True)).sum().backward()
    assert flops.total == 0


@pytest.mark.parametrize(
    "bench, override, message",
    [
        ("rollout", "model=baseline3", "Could not find 'model/baseline3' Available options in 'model': baseline1"),
        ("rollout", "data.youngs=1", "Could not override 'data.youngs'"),
        ("train", "model.net.width=0", "model.net.width=0: input should be greater than 0"),
        ("train", "+model.net.depth=3", "unexpected keyword argument 'depth'"),
        ("scaling", "data=elastic_beam", "data=elastic_beam: scaling runs on the mesh scenes"),
    ],
)
def test_a_bad_override_is_one_line_and_writes_nothing(tmp_path, monkeypatch, capsys, bench, override, message):
    out = tmp_path / "results"
    tiny = ["scale=tiny", f"paths.data_dir={tmp_path / 'data'}"]  # where a case gets as far as the data
    code, err = invoke(src.bench, [bench, override, *tiny, "--results", str(out)], monkeypatch, capsys)
    lines = err.splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0]
    assert not out.exists()


@pytest.mark.parametrize("option", [["train", "--iterations", "0"], ["scaling", "--nodes", "100,0"]])
def test_a_count_option_below_one_is_refused_naming_it(tmp_path, monkeypatch, capsys, option):
    code, err = invoke(src.bench, [*option, "--results", str(tmp_path)], monkeypatch, capsys)
    assert code == 2 and f"argument {option[1]}: invalid positive_int" in err
    assert not list(tmp_path.iterdir())


def test_rows_are_replaced_per_device_and_rows_from_before_devices_count_as_cpu(tmp_path):
    from src.bench import record

    (tmp_path / "bench").mkdir()
    key = {"scene": "plate", "scale": "default", "model": "piers"}
    pd.DataFrame([{**key, "speedup": 1.0}]).to_csv(tmp_path / "bench" / "rollout.csv", index=False)  # no device
    record("rollout.csv", pd.DataFrame([{**key, "device": "cpu", "speedup": 2.0}]), tmp_path)
    record("rollout.csv", pd.DataFrame([{**key, "device": "NVIDIA H100", "speedup": 30.0}]), tmp_path)
    rows = pd.read_csv(tmp_path / "bench" / "rollout.csv")
    assert sorted(zip(rows.device, rows.speedup)) == [("NVIDIA H100", 30.0), ("cpu", 2.0)]


def test_a_scaling_target_is_met_only_if_rollouts_and_training_both_meet_it(tmp_path):
    from src.reports.bench import write_bench_summary

    bench_dir = tmp_path / "bench"
    bench_dir.mkdir()
    rows = [
        {"scene": "plate", "method": method, "device": "cpu", "nodes": nodes, "exponent": rollout,
         "train_exponent": train, "rollout_seconds_per_step": 1e-3 * nodes,
         "train_seconds_per_window_step": 1e-3 * nodes, "date": "today"}
        for method, rollout, train in (("piers", 0.9, 1.0), ("baseline1", 1.0, 1.2), ("slow", 1.2, 0.9))
        for nodes in (100, 1000)
    ]
    pd.DataFrame(rows).to_csv(bench_dir / "scaling.csv", index=False)
    summary = write_bench_summary(bench_dir).read_text()
    verdicts = {line.split("|")[2].strip(): line.split("|")[-2].strip() for line in summary.splitlines()
                if line.startswith("| plate")}
    assert verdicts == {"piers": "meets nodes^1", "baseline1": "misses nodes^1", "slow": "misses nodes^1"}


def test_peers_benchmark_sets_our_networks_beside_plain_pytorch_and_pyg(tmp_path):
    out = tmp_path / "results"
    done = bench(out, "peers", "scale=tiny", "--repeats", "2", "--steps", "3", f"paths.data_dir={tmp_path / 'data'}")
    rows = pd.read_csv(out / "bench" / "peers.csv")
    assert sorted(set(zip(rows.model, rows.task, rows.implementation))) == sorted(
        [(m, t, i) for m in ("baseline1", "piers") for t in ("rollout", "train") for i in ("ours", "plain", "pyg")]
        + [("piers", t, "ours_unfused") for t in ("rollout", "train")])  # Piers' GRU off the fused kernel too
    assert (rows.seconds > 0).all() and (rows.spread >= 0).all() and (rows.rounds == 2).all()
    assert (rows[rows.implementation == "ours"].ratio_to_ours == 1).all()
    ours = rows[rows.implementation == "ours"].set_index(["model", "task"]).seconds
    for _, row in rows.iterrows():  # each ratio is of the medians the row and ours' row report
        assert row.ratio_to_ours == pytest.approx(row.seconds / ours[row.model, row.task], rel=0.01)
    assert (rows[rows.task == "train"].peak_mb > 0).all()  # training holds activations for the backward pass
    assert "x ours" in done.stdout and rows.threads.iloc[0] > 0 and rows.commit.notna().all()
    command = rows.command.iloc[0]  # repeats the options it ran with but not those at their defaults (--repeats 2)
    assert command.startswith("python -m src.bench peers --steps 3 --results ") and command.endswith(
        f"scale=tiny paths.data_dir={tmp_path / 'data'}")


def test_quality_benchmark_times_ours_and_the_plain_peer_to_each_fraction_of_zero_acceleration(tmp_path):
    out = tmp_path / "results"
    done = bench(out, "quality", "scale=tiny", "--models", "baseline1", f"paths.data_dir={tmp_path / 'data'}")
    rows = pd.read_csv(out / "bench" / "quality.csv")
    assert list(rows.implementation) == ["ours", "plain"] and (rows.train_seconds > 0).all()
    for fraction in ("0.5", "0.2"):  # the beam's targets (conf/bench.yaml)
        assert rows[f"seconds_to_{fraction}"].isna().eq(rows[f"steps_to_{fraction}"].isna()).all()
    assert "x zero acceleration after" in done.stdout


def test_time_to_quality_is_the_first_validation_at_or_below_the_fraction():
    from types import SimpleNamespace

    from src.bench import first_reached

    curve = [SimpleNamespace(step=s, wall_time=10.0 * s, value=v) for s, v in ((50, 0.9), (100, 0.45), (150, 0.5),
                                                                             (200, 0.19))]
    assert first_reached(curve, 0.5).step == 100 and first_reached(curve, 0.2).step == 200
    assert first_reached(curve, 0.1) is None


@pytest.mark.parametrize("model, rollout_verdict", [("baseline1", "meets 1 x"), ("piers", "misses 1.5 x")])
def test_the_summary_says_whether_ours_is_at_least_as_fast_as_the_fastest_peer(tmp_path, model, rollout_verdict):
    """Every model must be at least as fast as its fastest peer; Piers 1.5 x faster. Our
    network on its other GRU path is no peer: however fast, it does not move the verdict."""
    from src.reports.bench import write_bench_summary

    bench_dir = tmp_path / "bench"
    bench_dir.mkdir()
    key = {"scene": "elastic_beam", "scale": "default", "model": model, "device": "cpu", "unit": "per iteration",
           "spread": 0.0, "peak_mb": 1.0, "date": "today"}
    rows = [{**key, "task": task, "implementation": name, "seconds": ratio, "ratio_to_ours": ratio}
            for task, peers in (("train", (1.4, 0.8)), ("rollout", (1.2, 3.0)))
            for name, ratio in zip(("ours", "plain", "pyg", "ours_unfused"), (1.0, *peers, 0.1))]
    pd.DataFrame(rows).to_csv(bench_dir / "peers.csv", index=False)
    summary = write_bench_summary(bench_dir).read_text()
    ours = [line for line in summary.splitlines() if "| ours " in line]
    assert "misses" in ours[0] and rollout_verdict in ours[1]  # train: pyg is faster; rollout: 1.2 x the fastest


def test_the_summary_shows_the_time_each_model_took_to_reach_each_quality(tmp_path):
    from src.reports.bench import write_bench_summary

    bench_dir = tmp_path / "bench"
    bench_dir.mkdir()
    pd.DataFrame([{"scene": "elastic_beam", "scale": "default", "model": "baseline1", "implementation": "ours",
                   "device": "cpu", "train_seconds": 300.0, "seconds_to_0.5": 41.5, "steps_to_0.5": 150,
                   "seconds_to_0.2": None, "steps_to_0.2": None, "final_ratio": 0.21,
                   "test_one_step_vs_zero": 0.2, "date": "today"}]).to_csv(bench_dir / "quality.csv", index=False)
    summary = write_bench_summary(bench_dir).read_text()
    header = next(line for line in summary.splitlines() if line.startswith("| scene") and "seconds_to_0.5" in line)
    row = next(line for line in summary.splitlines() if line.startswith("| elastic_beam"))
    cells = dict(zip([c.strip() for c in header.split("|")], [c.strip() for c in row.split("|")]))
    assert (cells["seconds_to_0.5"], cells["seconds_to_0.2"], cells["steps_to_0.5"]) == ("41.5", "not reached", "150")


def test_timed_runs_use_the_threads_the_rows_report():
    """torch's benchmark Timer runs its statement on one thread unless told otherwise:
    every timing was a one-thread figure in rows saying two, until it was told."""
    before = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        seen: list[int] = []
        src.bench.interleaved_seconds({"a": lambda: seen.append(torch.get_num_threads())}, rounds=2, number=1)
        assert len(seen) >= 3 and set(seen) == {2}  # the warm-up and both rounds
        assert torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(before)
