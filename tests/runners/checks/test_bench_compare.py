"""`runners.checks.bench_compare`: a bad revision is refused with exit status 2; every belief
row of a bench report is compared."""

from runners.checks.bench_compare import main


def test_unknown_revision_exits_2_naming_it(capsys):
    assert main(["no-such-revision-xyz"]) == 2
    err = capsys.readouterr().err
    assert "no-such-revision-xyz" in err and "Traceback" not in err


def test_bad_rounds_exit_2(capsys):
    assert main(["HEAD", "--rounds", "0"]) == 2
    assert "--rounds" in capsys.readouterr().err


def test_every_belief_row_of_a_report_is_compared():
    from runners.checks.bench_compare import belief_medians

    report = {
        "queries": 20000,
        "exp1": {"samples": 2, "p50_ms": 2.3, "max_ms": 2.5},
        "lanes_following": {"samples": 1, "p50_ms": 8.1, "max_ms": 8.3},
        "line_of_sight": {"frame_p50_ms": 0.07},
        "jit_compile_cold_s": 11.1,
    }
    assert belief_medians(report) == {"exp1": 2.3, "lanes_following": 8.1}
