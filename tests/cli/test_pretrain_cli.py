"""``python -m core pretrain``: bad options end as one line on stderr with exit code 2."""

import pytest
import torch

from core.cli import main


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--clusters", "10-5", "--minutes", "1"], "--clusters"),
        (["--clusters", "1-10", "--minutes", "1"], "--clusters"),
        (["--clusters", "ten", "--minutes", "1"], "--clusters"),
        (["--minutes", "0"], "--minutes"),
        (["--minutes", "1", "--lr", "-1"], "--lr"),
        (["--minutes", "1", "--rollouts-cost", "0"], "--rollouts-cost"),
        (["--minutes", "1", "--max-steps", "0"], "--max-steps"),
        (["--minutes", "1", "--device", "tpu"], "--device"),
        (["--minutes", "1", "--min-aspect", "1.5"], "--min-aspect"),
        (["--minutes", "1", "--min-aspect", "0"], "--min-aspect"),
        (["--minutes", "1", "--curriculum", "100"], "--curriculum"),
        (["--minutes", "1", "--curriculum", "1:10"], "--curriculum"),
        (["--minutes", "1", "--validation-clusters", "20,x"], "--validation-clusters"),
        (["--minutes", "1", "--validation-clusters", "20,900"], "--validation-clusters"),
        (["--minutes", "1", "--validation-starts", "0"], "--validation-starts"),
    ],
)
def test_bad_options_are_one_line_errors(tmp_path, capsys, argv, needle):
    with pytest.raises(SystemExit) as e:
        main(["pretrain", "--out", str(tmp_path / "w.pt"), *argv])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1


def test_resume_without_checkpoint_and_overwrite_are_refused(tmp_path, capsys):
    out = tmp_path / "w.pt"
    assert main(["pretrain", "--minutes", "1", "--out", str(out), "--resume"]) == 2
    assert "does not exist" in capsys.readouterr().err
    (tmp_path / "w.pt.ckpt").write_bytes(b"x")
    assert main(["pretrain", "--minutes", "1", "--out", str(out)]) == 2
    assert "--resume" in capsys.readouterr().err
    assert main(["pretrain", "--minutes", "1", "--out", str(out), "--resume"]) == 2
    err = capsys.readouterr().err.strip()
    assert "not a readable pretraining checkpoint" in err and len(err.splitlines()) == 1


def test_init_with_resume_or_from_a_missing_file_is_refused(tmp_path, capsys):
    out = tmp_path / "w.pt"
    weights = tmp_path / "start.pt"
    weights.write_bytes(b"x")
    assert main(["pretrain", "--minutes", "1", "--out", str(out), "--init", str(weights), "--resume"]) == 2
    assert "pass one of them" in capsys.readouterr().err
    assert main(["pretrain", "--minutes", "1", "--out", str(out), "--init", str(tmp_path / "no.pt")]) == 2
    err = capsys.readouterr().err.strip()
    assert "--init" in err and "does not exist" in err and len(err.splitlines()) == 1
    assert main(["pretrain", "--minutes", "1", "--out", str(out), "--init", str(weights)]) == 2
    err = capsys.readouterr().err.strip()
    assert "start.pt" in err and len(err.splitlines()) == 1
    assert not out.exists()


@pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has CUDA")
def test_cuda_without_a_cuda_device_is_a_one_line_error(tmp_path, capsys):
    out = tmp_path / "w.pt"
    assert main(["pretrain", "--minutes", "1", "--out", str(out), "--device", "cuda"]) == 2
    err = capsys.readouterr().err.strip()
    assert "--device cuda" in err and "no CUDA device" in err and len(err.splitlines()) == 1
    assert not out.exists() and not (tmp_path / "w.pt.ckpt").exists()


def test_world_size_without_torchrun_is_a_one_line_error(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("WORLD_SIZE", "2")
    monkeypatch.setenv("RANK", "0")
    for name in ("MASTER_ADDR", "MASTER_PORT", "LOCAL_RANK"):
        monkeypatch.delenv(name, raising=False)
    assert main(["pretrain", "--minutes", "1", "--out", str(tmp_path / "w.pt")]) == 2
    err = capsys.readouterr().err.strip()
    assert "torchrun" in err and len(err.splitlines()) == 1
