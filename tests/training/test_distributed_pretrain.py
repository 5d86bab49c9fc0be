"""``torchrun --nproc-per-node 2 -m core pretrain``: two CPU processes make one process's updates, a killed
run resumes, and a checkpoint moves between 1 and 2 processes.

Each run is a real torchrun (``--standalone``: its rendezvous binds port 0 on localhost, so it takes a free
port; gloo on the loopback interface) of the CLI on a tiny config (K 5-8, B x P x K about 400) with a
one-instance validation set placed beside ``--out`` beforehand (no reference to solve).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from core.agents.attention import AttentionPolicy, PolicyConfig
from core.training.pretrain import PretrainConfig, build_validation, load_checkpoint, pretrain
from tests.helpers import wait_for

pytestmark = pytest.mark.slow

STEPS = 6
COST = 400
VALID = dict(valid_ks=(5,), valid_per_k=1)
# What the CLI builds from the options below, on 2 ranks (B rounded up to even).
CONFIG = PretrainConfig(
    min_clusters=5,
    max_clusters=8,
    rollouts_cost=COST,
    validate_every_min=100.0,
    checkpoint_every_min=100.0,
    batch_multiple=2,
)
ENV = dict(os.environ, GLOO_SOCKET_IFNAME="lo", OMP_NUM_THREADS="1", PYTHONUNBUFFERED="1")


@pytest.fixture(scope="module")
def validation(tmp_path_factory):
    path = tmp_path_factory.mktemp("valid") / "valid.npz"
    build_validation((5,), 1).save(path)
    return path


def _out(folder: Path, name: str, validation: Path) -> Path:
    out = folder / name
    shutil.copy(validation, f"{out}.valid.npz")
    return out


def _torchrun(out: Path, *options: str, validate_every: str = "100") -> list[str]:
    return [
        sys.executable,
        "-m",
        "torch.distributed.run",
        "--standalone",
        "--nproc-per-node",
        "2",
        "-m",
        "core",
        "pretrain",
        "--clusters",
        "5-8",
        "--rollouts-cost",
        str(COST),
        "--minutes",
        "100",
        "--validate-every",
        validate_every,
        "--quiet",
        "--out",
        str(out),
        *options,
    ]


def _run(cmd: list[str]) -> subprocess.CompletedProcess:
    done = subprocess.run(cmd, env=ENV, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    return done


def _children(pid: int) -> list[int]:
    """The processes whose parent is ``pid`` (from /proc)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        if int(fields[1]) == pid:
            found.append(int(stat.parent.name))
    return found


def _kill_job(run: subprocess.Popen) -> None:
    """SIGKILL torchrun's process group and its workers' (torchrun starts each worker in a session of its
    own, so killing torchrun alone would leave them training)."""
    workers = _children(run.pid)
    for pgid in (*workers, run.pid):
        with contextlib.suppress(ProcessLookupError):
            os.killpg(pgid, signal.SIGKILL)
    run.wait(timeout=60)
    wait_for(lambda: all(not Path(f"/proc/{w}").exists() or _zombie(w) for w in workers), timeout=30)


def _zombie(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] == "Z"
    except OSError:
        return True


def _model(out: Path) -> dict:
    return load_checkpoint(Path(f"{out}.ckpt"))["model"]


def _assert_close_updates(a: dict, b: dict) -> None:
    """Parameters equal to float tolerance. The attention layers' key biases (in_proj_bias[d:2d]) are left
    out: their gradient is zero in exact arithmetic (softmax ignores a shift of every score), so it is
    rounding noise of about 1e-10, and Adam, which divides by its own magnitude, turns that noise into
    steps of up to the learning rate whose sign differs with the summation order."""
    d = PolicyConfig().embed_dim
    for k in a:
        x, y = a[k], b[k]
        if k.endswith("attn.in_proj_bias"):
            x, y = torch.cat([x[:d], x[2 * d :]]), torch.cat([y[:d], y[2 * d :]])
        torch.testing.assert_close(x, y, rtol=1e-4, atol=1e-5, msg=lambda m, k=k: f"{k}: {m}")


@pytest.fixture(scope="module")
def straight(tmp_path_factory, validation):
    """An uninterrupted 2-process run of STEPS steps: its output path."""
    out = _out(tmp_path_factory.mktemp("straight"), "w.pt", validation)
    done = _run(_torchrun(out, "--max-steps", str(STEPS)))
    assert f"{STEPS} steps on 2 processes" in done.stdout
    return out


def test_two_processes_make_the_updates_of_one_process(tmp_path, straight):
    torch.set_num_threads(1)
    one = pretrain(tmp_path / "one.pt", minutes=100.0, config=CONFIG, max_steps=STEPS, **VALID)
    two = load_checkpoint(Path(f"{straight}.ckpt"))
    mine = load_checkpoint(tmp_path / "one.pt.ckpt")
    assert one.step == two["state"]["step"] == STEPS
    assert mine["config"] == two["config"]
    # The same random stream: both generators end in the same state.
    assert mine["numpy_rng"] == two["numpy_rng"]
    assert torch.equal(mine["torch_rng"], two["torch_rng"])
    _assert_close_updates(mine["model"], two["model"])
    # Training changed the weights at all.
    assert not torch.equal(mine["model"]["project_kv.weight"], _initial()["project_kv.weight"])


def _initial() -> dict:
    torch.manual_seed(0)
    return AttentionPolicy().state_dict()


def test_a_killed_two_process_run_resumes_where_its_checkpoint_stopped(tmp_path, straight, validation):
    out = _out(tmp_path, "w.pt", validation)
    ckpt = Path(f"{out}.ckpt")
    # A checkpoint after every step (validate-every is a few microseconds), no step limit: it runs until
    # it is killed.
    cmd = _torchrun(out, validate_every="1e-7")
    run = subprocess.Popen(
        cmd, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True
    )
    try:

        def checkpoint_step() -> int | None:
            if run.poll() is not None:
                raise AssertionError(f"the run ended by itself: {run.stderr.read()[-2000:]!r}")
            try:
                step = load_checkpoint(ckpt)["state"]["step"]
            except ValueError:  # not written yet
                return None
            return step if step >= 2 else None

        wait_for(checkpoint_step, timeout=240, interval=0.05)
    finally:
        _kill_job(run)
    killed = load_checkpoint(ckpt)
    saved_step = killed["state"]["step"]
    assert 2 <= saved_step < STEPS, "killed too late to show a resume"
    shutil.copy(ckpt, tmp_path / "copy.ckpt")

    done = _run(_torchrun(out, "--resume", "--max-steps", str(STEPS), validate_every="1e-7"))
    assert f"resumed {ckpt} at step {saved_step}," in done.stderr
    assert f"{STEPS} steps on 2 processes" in done.stdout
    resumed = load_checkpoint(ckpt)
    assert resumed["state"]["step"] == STEPS
    assert len(resumed["meta"]["commands"]) == 2
    # The 2-process run continued exactly from the saved state: bitwise the uninterrupted run's.
    straight_model = _model(straight)
    assert all(torch.equal(v, straight_model[k]) for k, v in resumed["model"].items())

    # The same checkpoint resumes in one process, on the same global batches (B even), to float tolerance.
    again = tmp_path / "again.pt"
    shutil.copy(tmp_path / "copy.ckpt", f"{again}.ckpt")
    shutil.copy(validation, f"{again}.valid.npz")
    torch.set_num_threads(1)
    state = pretrain(again, minutes=100.0, resume=True, max_steps=STEPS, **VALID)
    assert state.step == STEPS
    one = load_checkpoint(Path(f"{again}.ckpt"))
    assert one["config"]["batch_multiple"] == 2
    assert one["numpy_rng"] == resumed["numpy_rng"]
    _assert_close_updates(one["model"], straight_model)


def test_a_one_process_checkpoint_resumes_on_two_processes(tmp_path, straight, validation):
    out = _out(tmp_path, "w.pt", validation)
    torch.set_num_threads(1)
    pretrain(out, minutes=100.0, config=CONFIG, max_steps=3, **VALID)
    done = _run(_torchrun(out, "--resume", "--max-steps", str(STEPS)))
    assert "at step 3," in done.stderr
    two = load_checkpoint(Path(f"{out}.ckpt"))
    assert two["state"]["step"] == STEPS
    _assert_close_updates(two["model"], _model(straight))
