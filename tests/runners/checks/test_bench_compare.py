"""`runners.checks.bench_compare`: a bad revision is refused with exit status 2."""

from runners.checks.bench_compare import main


def test_unknown_revision_exits_2_naming_it(capsys):
    assert main(["no-such-revision-xyz"]) == 2
    err = capsys.readouterr().err
    assert "no-such-revision-xyz" in err and "Traceback" not in err


def test_bad_rounds_exit_2(capsys):
    assert main(["HEAD", "--rounds", "0"]) == 2
    assert "--rounds" in capsys.readouterr().err
