"""``python -m core pretrain``: bad options end as one line on stderr with exit code 2."""

import pytest

from core.cli import main


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--clusters", "10-5", "--minutes", "1"], "--clusters"),
        (["--clusters", "1-10", "--minutes", "1"], "--clusters"),
        (["--clusters", "ten", "--minutes", "1"], "--clusters"),
        (["--minutes", "0"], "--minutes"),
        (["--minutes", "1", "--lr", "-1"], "--lr"),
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
