"""Experiment jobs: stable keys, the result store, resuming an interrupted sweep, local pool = sequential =
Ray, the reference columns, and the command line's errors."""

from __future__ import annotations

import io
import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
import uuid
from pathlib import Path

import numpy as np
import pytest

from core.cli import main
from core.experiments import protocol, tables
from core.experiments.protocol import (
    TABLES,
    InstanceSpec,
    JobSpec,
    TableProtocol,
    scaled_scenario_params,
    scaling_jobs,
    table_jobs,
)
from core.experiments.runner import execute_job, run_sweep
from core.experiments.store import ResultStore
from core.model.params import GameParams, ScenarioParams
from tests.helpers import REPO, TINY, TINY_GAME, TINY_SCENARIO, tiny_jobs

# ---------------------------------------------------------------------------------------------- keys


def test_keys_are_stable_and_name_everything_that_defines_a_job():
    jobs = tiny_jobs()
    keys = [j.key for j in jobs]
    assert len(set(keys)) == len(keys) == 6  # 2 seeds x (2 algorithms + 1 reference)
    assert keys == [j.key for j in tiny_jobs()]
    assert all(JobSpec.from_dict(json.loads(json.dumps(j.to_dict()))).key == j.key for j in jobs)
    train = jobs[1]
    assert train.key.startswith("gf-dueling_lr0.01_K6x5-seed0_s0_ep32_")
    other_epochs = table_jobs(TINY, 2, epochs=64, scenario=TINY_SCENARIO, game=TINY_GAME)[1]
    assert other_epochs.epochs == 64 and other_epochs.key != train.key
    for changed in (
        table_jobs(
            TableProtocol("t", "t", "gf-dueling", "dueling", (0.002,)),
            2,
            scenario=TINY_SCENARIO,
            game=TINY_GAME,
        )[1],
        table_jobs(
            TINY, 2, scenario=ScenarioParams(num_sensors=30, num_clusters=6, width_m=5000.0), game=TINY_GAME
        )[1],
        table_jobs(TINY, 2, scenario=TINY_SCENARIO, game=GameParams(nop_epochs=32, rounds=3))[1],
    ):
        assert changed.key != train.key
    assert tiny_jobs(ref_time_limit_s=0.3)[2].key != jobs[2].key


def test_editing_the_learners_code_gives_new_keys(monkeypatch):
    before = [j.key for j in tiny_jobs()]
    monkeypatch.setattr(protocol, "code_fingerprint", lambda: "edited")
    after = [j.key for j in tiny_jobs()]
    assert all(a != b and a.rsplit("_", 1)[0] == b.rsplit("_", 1)[0] for a, b in zip(after, before))


def test_paper_protocol_and_scaled_instances():
    jobs = table_jobs(TABLES["table2"], 5)
    assert len(jobs) == 5 * (3 * 2 + 1)
    assert {j.learning_rate_nop for j in jobs if j.kind == "train"} == {0.004, 0.0004, 0.00004}
    assert {j.learning_rate_chp for j in jobs if j.algo == "gf-dqn"} == {0.001}
    assert all(j.instance.is_paper and j.epochs == 4000 for j in jobs if j.kind == "train")
    assert scaled_scenario_params(20) == ScenarioParams()
    p = scaled_scenario_params(50)
    assert p.num_sensors == 500 and p.width_m * p.depth_m == pytest.approx(7000 * 2000 * 50 / 20)
    assert p.width_m / p.depth_m == pytest.approx(3.5)
    sj = scaling_jobs((10, 50), 2, epochs=100)
    assert len(sj) == 2 * 2 * 3 and {j.algo for j in sj if j.kind == "train"} == {"gf-dueling", "dueling"}
    assert {j.learning_rate_nop for j in sj if j.kind == "train"} == {0.01}  # Table 1 Dueling NOP
    s = InstanceSpec(3, scaled_scenario_params(10)).build()
    assert (s.num_clusters, s.num_sensors) == (10, 100) and np.all(s.cluster_sizes == 10)


# ---------------------------------------------------------------------------------------------- store


def test_store_round_trip_and_unusable_files_count_as_missing(tmp_path):
    store = ResultStore(tmp_path)
    job = tiny_jobs()[0]
    assert store.load(job) is None
    store.save(job, {"kind": "train", "x": [1.0, math.nan]})
    assert store.load(job)["x"][0] == 1.0
    assert [p.name for p in store.folder.iterdir()] == [f"{job.key}.json"]  # no temporary files left
    store.path(job).write_text('{"format": "uav-wsn-experiment-job", "key": "')  # torn / foreign file
    assert store.load(job) is None
    other = tiny_jobs()[1]
    store.path(other).write_text(store.path(job).read_text())
    done, todo = store.split([job, other, job])
    assert done == {} and todo == [job, other]


# ---------------------------------------------------------------------------------------------- resume


def fake_job(i: int) -> JobSpec:
    return JobSpec("reference", InstanceSpec(i, TINY_SCENARIO), i, reference_time_limit_s=1.0)


def fake_result(spec: JobSpec) -> dict:
    energy = 1000.0 + spec.seed
    part = {"energy_j": energy, "tour_length": energy, "wall_s": 0.0}
    return {
        "kind": "reference",
        "instance": spec.instance.label,
        "seed": spec.seed,
        "reference": part,
        "central": part,
    }


class Interrupt(Exception):
    pass


def interrupt_after(k: int):
    seen = []

    def on_result(spec, result):
        seen.append(spec.key)
        if len(seen) == k:
            raise Interrupt

    return on_result


def test_an_interrupted_sequential_sweep_resumes_with_exactly_the_missing_jobs(tmp_path):
    jobs = [fake_job(i) for i in range(7)]
    executed: list[str] = []

    def execute(spec):
        executed.append(spec.key)
        return fake_result(spec)

    log = io.StringIO()
    with pytest.raises(Interrupt):
        run_sweep(jobs, tmp_path, execute=execute, workers=1, on_result=interrupt_after(3), stream=log)
    assert len(executed) == 3 and len(list((tmp_path / "jobs").glob("*.json"))) == 3
    assert "[3/7]" in log.getvalue() and "ETA" in log.getvalue()
    first = list(executed)
    executed.clear()
    log = io.StringIO()
    sweep = run_sweep(jobs, tmp_path, execute=execute, workers=1, stream=log)
    assert sorted(executed) == sorted(j.key for j in jobs if j.key not in first)
    assert sweep.skipped == first and sorted(sweep.ran) == sorted(executed)
    assert "7 jobs: 3 already finished, 4 to run" in log.getvalue()
    assert set(sweep.results) == {j.key for j in jobs}
    executed.clear()
    assert run_sweep(jobs, tmp_path, execute=execute, workers=1, progress=False).ran == [] and executed == []


def marker_execute(spec: JobSpec) -> dict:
    """Runs in a pool worker: leaves one marker file per execution, takes a moment like a real job.

    With ``EXPERIMENT_TEST_SLOW`` set, jobs after the first two take 5 s: an interruption after two results
    then always finds jobs still running or queued, however loaded the machine (the pool keeps feeding its
    workers while the parent's main thread waits for a time slice)."""
    folder = Path(os.environ["EXPERIMENT_TEST_MARKERS"])
    (folder / f"{spec.key}.{uuid.uuid4().hex}").touch()
    time.sleep(5.0 if spec.seed >= 2 and os.environ.get("EXPERIMENT_TEST_SLOW") else 0.3)
    return fake_result(spec)


def executions(folder: Path) -> list[str]:
    return sorted(p.name.rsplit(".", 1)[0] for p in folder.iterdir())


@pytest.mark.slow
def test_an_interrupted_pool_sweep_resumes_with_exactly_the_missing_jobs(tmp_path, monkeypatch):
    jobs = [fake_job(i) for i in range(8)]
    markers = tmp_path / "markers"
    markers.mkdir()
    monkeypatch.setenv("EXPERIMENT_TEST_MARKERS", str(markers))
    monkeypatch.setenv("EXPERIMENT_TEST_SLOW", "1")
    out = tmp_path / "out"
    with pytest.raises(Interrupt):
        run_sweep(jobs, out, execute=marker_execute, workers=2, on_result=interrupt_after(2), progress=False)
    monkeypatch.delenv("EXPERIMENT_TEST_SLOW")
    stored = ResultStore(out).split(jobs)[0]
    assert len(stored) == 2  # the jobs running at the interruption were ended and not stored
    assert len(executions(markers)) < len(jobs)
    for p in markers.iterdir():
        p.unlink()
    sweep = run_sweep(jobs, out, execute=marker_execute, workers=2, progress=False)
    assert executions(markers) == sorted(j.key for j in jobs if j.key not in stored)
    assert set(sweep.results) == {j.key for j in jobs} and not sweep.failed


def test_a_failing_job_is_reported_and_the_others_are_kept(tmp_path):
    jobs = [fake_job(i) for i in range(3)]

    def execute(spec):
        if spec.seed == 1:
            raise RuntimeError("boom")
        return fake_result(spec)

    sweep = run_sweep(jobs, tmp_path, execute=execute, workers=1, progress=False)
    assert len(sweep.results) == 2 and len(sweep.failed) == 1 and "boom" in str(sweep.failed[0])
    sweep = run_sweep(jobs, tmp_path, execute=fake_result, workers=1, progress=False)
    assert sweep.ran == [jobs[1].key]


@pytest.mark.slow
def test_a_killed_sweep_loses_no_finished_job(tmp_path):
    """SIGKILL the whole sweep (parent and pool) mid-way, restart: only the unfinished jobs run."""
    (tmp_path / "slowjobs.py").write_text(
        textwrap.dedent("""
        import time
        from core.experiments.runner import execute_job

        def execute(spec):
            time.sleep(1.0)
            return execute_job(spec)
    """)
    )
    script = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(tmp_path)!r})
        sys.path.insert(0, {str(REPO)!r})
        import slowjobs
        from tests.helpers import tiny_jobs
        from core.experiments.runner import run_sweep
        if __name__ == "__main__":
            run_sweep(tiny_jobs(3), {str(tmp_path / "out")!r}, execute=slowjobs.execute, workers=2)
    """)
    (tmp_path / "sweep.py").write_text(script)
    proc = subprocess.Popen(
        [sys.executable, str(tmp_path / "sweep.py")],
        cwd=REPO,
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    jobs = tiny_jobs(3)
    store = ResultStore(tmp_path / "out")
    try:
        deadline = time.monotonic() + 120
        while len(store.split(jobs)[0]) < 2 and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    finished = store.split(jobs)[0]
    assert 2 <= len(finished) < len(jobs)
    sweep = run_sweep(jobs, tmp_path / "out", workers=1, progress=False)
    assert sorted(sweep.skipped) == sorted(finished)
    assert sorted(sweep.ran) == sorted(j.key for j in jobs if j.key not in finished)


# ---------------------------------------------------------------------------------------------- real jobs

TIMING_FIELDS = ("wall_s", "train_wall_s")


def comparable(result: dict) -> dict:
    """The result without wall-clock figures (and PyVRP's time-bounded iteration count; nan made
    comparable)."""
    out = {k: v for k, v in result.items() if k not in TIMING_FIELDS}
    if "history" in out:
        out["history"] = {
            k: [None if isinstance(x, float) and math.isnan(x) else x for x in v]
            for k, v in out["history"].items()
            if k != "wall_s"
        }
    for part in ("reference", "central"):
        if part in out:
            out[part] = {k: v for k, v in out[part].items() if k not in ("wall_s", "iterations")}
    return out


@pytest.fixture(scope="module")
def pool_results(tmp_path_factory) -> dict[str, dict]:
    jobs = tiny_jobs()
    return run_sweep(jobs, tmp_path_factory.mktemp("pool"), workers=2, progress=False).results


@pytest.mark.slow
def test_sequential_and_pool_give_identical_results(pool_results, tmp_path):
    sweep = run_sweep(tiny_jobs(), tmp_path, workers=1, progress=False)
    assert not sweep.failed and set(sweep.results) == set(pool_results)
    for key, result in sweep.results.items():
        assert comparable(result) == comparable(pool_results[key]), key
    assert comparable(execute_job(tiny_jobs()[1])) == comparable(pool_results[tiny_jobs()[1].key])


@pytest.mark.slow
def test_ray_and_local_runners_give_identical_results(pool_results, tmp_path):
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, logging_level="ERROR", log_to_driver=False)
    try:
        sweep = run_sweep(tiny_jobs(), tmp_path, ray_address="auto", progress=False)
    finally:
        ray.shutdown()
    assert not sweep.failed and set(sweep.results) == set(pool_results)
    for key, result in sweep.results.items():
        assert comparable(result) == comparable(pool_results[key]), key


def test_reference_columns_are_consistent(pool_results):
    runs, refs = tables.summarize(pool_results.values())
    assert len(runs) == 4 and len(refs) == 2
    tol = 1e-6  # PyVRP measures in whole millimetres
    for ref in refs:
        mine = [r for r in runs if r.instance == ref.instance]
        assert ref.reference_energy_j <= min(r.best_energy_j for r in mine) * (1 + tol)
        assert ref.reference_energy_j <= ref.central_energy_j * (1 + tol)
        baseline = [r for r in mine if r.algo == "dueling"]
        # The baseline flies the central sinks: it cannot beat the optimal order through them.
        assert all(r.best_energy_j >= ref.central_energy_j * (1 - tol) for r in baseline)
    row = tables.comparison_rows(TINY, runs, refs)[0]
    assert row.method_best_gap_percent >= -1e-4 and row.baseline_best_gap_percent >= -1e-4


# ---------------------------------------------------------------------------------------------- command line


@pytest.mark.parametrize(
    "argv, message",
    [
        (["experiment", "table9"], "invalid choice: 'table9'"),
        (["experiment", "table2", "--seeds", "0"], "--seeds: must be >= 1, got 0"),
        (["experiment", "table2", "--epochs", "-3"], "--epochs: must be >= 1"),
        (["experiment", "table2", "--workers", "0"], "--workers: must be >= 1"),
        (["experiment", "table2", "--workers", "2", "--ray", "auto"], "not allowed with argument"),
        (["experiment", "scaling", "--clusters", "10,x"], "comma-separated integers"),
        (["experiment", "table3", "--clusters", "10"], "--clusters applies to the scaling experiment only"),
    ],
)
def test_cli_errors_are_one_line_with_exit_code_2(argv, message, capsys, tmp_path):
    argv = [*argv, "--out", str(tmp_path / "out")]
    try:
        code = main(argv)
    except SystemExit as e:
        code = e.code
    err = capsys.readouterr().err
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and message in err


def test_an_unreachable_ray_address_is_one_line_with_exit_code_2(capsys, tmp_path):
    pytest.importorskip("ray")
    code = main(
        [
            "experiment",
            "scaling",
            "--clusters",
            "2",
            "--seeds",
            "1",
            "--ray",
            "127.0.0.1:1",
            "--out",
            str(tmp_path),
        ]
    )
    err = capsys.readouterr().err
    assert (
        code == 2
        and len(err.strip().splitlines()) == 1
        and "cannot reach a Ray cluster at 127.0.0.1:1" in err
    )


@pytest.mark.slow
def test_cli_scaling_writes_the_outputs_and_reuses_them(tmp_path):
    out = tmp_path / "scaling"
    cmd = [
        sys.executable,
        "-m",
        "core",
        "experiment",
        "scaling",
        "--clusters",
        "2,3",
        "--seeds",
        "1",
        "--epochs",
        "16",
        "--ref-time-limit",
        "0.1",
        "--workers",
        "1",
        "--out",
        str(out),
    ]
    first = subprocess.run(cmd, check=False, cwd=REPO, capture_output=True, text=True, timeout=120)
    assert first.returncode == 0, first.stderr
    assert "| 3 | 30 | 2.1 | G-F Dueling |" in first.stdout
    assert "6 jobs: 0 already finished, 6 to run" in first.stderr and "[6/6]" in first.stderr
    for name in ("scaling.md", "scaling.csv", "scaling_runs.csv", "scaling.html", "protocol.json"):
        assert (out / name).stat().st_size > 0
    assert len(list((out / "jobs").glob("*.json"))) == 6
    second = subprocess.run(cmd, check=False, cwd=REPO, capture_output=True, text=True, timeout=120)
    assert second.returncode == 0 and "6 jobs: 6 already finished, 0 to run" in second.stderr
    assert second.stdout.split("\n\n")[:3] == first.stdout.split("\n\n")[:3]  # same table from the store
