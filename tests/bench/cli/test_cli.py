"""bench.cli.main: bad input gives one line naming what is wrong and what is valid, exit code 2."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import solvers
from bench.cli import main as cli

REPO = Path(__file__).resolve().parents[3]


def run_cli(capsys, *argv):
    rc = cli.main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.mark.parametrize(
    "argv, pattern",
    [
        (
            ["run", "--scenario", "case_x"],
            "unknown scenario 'case_x'; valid: case_i, case_i_fit, case_i_fit_free, case_i_free, "
            "case_ii",
        ),
        (["run", "--solver", "nosuch"], "unknown solver 'nosuch'; valid: "),
        (["run", "--profile", "ultra"], "unknown profile 'ultra'; valid: default, high, low, mid"),
        (
            ["run", "--suite", "nope"],
            "invalid choice: 'nope' (choose from 'paper', 'quick'",
        ),
        (["run", "--family", "random", "--seeds", "3-1"], "'3-1' is not a range"),
        (["run", "--family", "random", "--n", "1"], "every number of joints must be >= 2"),
        (["run", "--family", "nope"], "expected a family (random, scale"),
        (
            ["scenario", "--family", "random", "--seed", "0", "--n", "1", "--out", "x.toml"],
            "argument --n: expected a number of joints in 2..20, got 1",
        ),
        (
            ["run", "--mode", "open_loop"],
            "unknown mode 'open_loop'; valid: replay, closed_loop",
        ),
        (["run", "--repeats", "0"], "expected a positive integer, got 0"),
        (["run", "--timeout", "-3"], "expected a positive number of seconds"),
        (["run", "--warmup", "-5"], "expected an integer >= -1"),
        (["run", "--pass-budget", "inf"], "expected seconds >= 0"),
        (["run", "--resume"], "--resume needs --out DIR"),
        (["run", "--frobnicate"], "unrecognized arguments: --frobnicate"),
        (["bogus"], "invalid choice: 'bogus'"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(capsys, argv, pattern):
    rc, out, err = run_cli(capsys, *argv)
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("error: ")
    assert pattern in lines[0]
    assert "Traceback" not in err


def test_unknown_solver_lists_the_available_ones(capsys):
    rc, _, err = run_cli(capsys, "run", "--solver", "nosuch")
    assert rc == 2 and all(name in err for name in solvers.available())


def test_unwritable_or_occupied_out(capsys, tmp_path):
    (tmp_path / "afile").write_text("")
    rc, _, err = run_cli(
        capsys, "run", "--suite", "quick", "--out", str(tmp_path / "afile" / "sub")
    )
    assert rc == 2 and "not writable" in err and str(tmp_path / "afile" / "sub") in err
    rc, _, err = run_cli(capsys, "run", "--suite", "quick", "--out", str(tmp_path))
    assert rc == 2 and "exists and is not empty; pass --resume" in err
    rc, _, err = run_cli(capsys, "run", "--resume", "--out", str(tmp_path / "nothing"))
    assert rc == 2 and "meta.json" in err


def test_report_and_compare_reject_a_folder_that_is_not_results(capsys, tmp_path):
    rc, _, err = run_cli(capsys, "report", str(tmp_path))
    assert rc == 2 and "not a results folder" in err
    rc, _, err = run_cli(capsys, "compare", str(tmp_path), str(tmp_path))
    assert rc == 2 and "not a results folder" in err


def test_list_names_everything(capsys):
    rc, out, _ = run_cli(capsys, "list")
    assert rc == 0
    for name in [
        "case_i",
        "case_ii_free",
        *solvers.available(),
        *solvers.profiles(),
        "paper",
        "quick",
        "scale",
        "random",
        "families (",
    ]:
        assert name in out
    assert "solvers unavailable:" in out
    for name in solvers.unavailable():
        assert name in out


def test_real_entry_point_exit_code():
    p = subprocess.run(
        [sys.executable, "-m", "bench", "run", "--profile", "ultra"],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 2
    assert (
        p.stderr.strip().splitlines() == [p.stderr.strip()]
        and "unknown profile 'ultra'" in p.stderr
    )


# ---------------------------------------------------------------- issue 10, class 8


@pytest.mark.parametrize("option", ["--solver", "--scenario", "--profile", "--mode"])
def test_an_empty_selection_is_refused_not_the_whole_suite(capsys, option, tmp_path):
    rc, _, err = run_cli(capsys, "run", option, "", "--out", str(tmp_path / "o"))
    assert rc == 2 and f"{option}: empty value" in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists()


def test_mode_takes_a_comma_list():
    from bench.plan.suites import resolve

    args = cli.build_parser().parse_args(["run", "--mode", "replay,closed_loop"])
    jobs = resolve("quick", ["case_i"], ["reference"], ["mid"], args.mode, ["case_i"])
    assert {j.mode for j in jobs} == {"replay", "closed_loop"}


def test_out_naming_a_file_and_foreign_folders_are_one_line(capsys, tmp_path):
    f = tmp_path / "afile"
    f.write_text("x")
    rc, _, err = run_cli(capsys, "run", "--suite", "quick", "--out", str(f))
    assert rc == 2 and "not a folder" in err and err.count("\n") == 1
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "jobs.parquet").write_bytes(b"PAR1 garbage")
    (foreign / "meta.json").write_text("{}")
    for argv in (["report", str(foreign)], ["compare", str(foreign), str(foreign)]):
        rc, _, err = run_cli(capsys, *argv)
        assert rc == 2 and err.startswith("error: ") and err.count("\n") == 1, err
        assert "unreadable ledger" in err


@pytest.mark.parametrize("command", ["overhead", "work-precision"])
def test_the_experiments_bad_arguments_are_one_line(capsys, command):
    rc, _, err = run_cli(capsys, command, "--no-such-option")
    assert rc == 2 and err.startswith("error: ") and err.count("\n") == 1, err


def test_a_write_failure_is_one_line_naming_resume(capsys, tmp_path, monkeypatch):
    from bench.results import storage

    def full(*a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(storage, "write_atomic", full)
    out = tmp_path / "o"
    rc, _, err = run_cli(
        capsys, "run", "--scenario", "case_i", "--solver", "reference", "--mode", "replay",
        "--profile", "mid", "--out", str(out), "--quiet",
    )  # fmt: skip
    assert rc == 2 and "No space left on device" in err and "--resume" in err
    assert err.strip().splitlines()[-1].startswith("error: ")


def test_a_real_file_size_limit_is_one_line_and_resume_recovers(tmp_path):
    """`ulimit -f` (Python ignores SIGXFSZ: writes fail with EFBIG): one line, exit 2; then
    --resume without the limit finishes the run and the folder verifies."""
    from bench.results import folder as results_folder

    out = tmp_path / "o"
    tiny = tmp_path / "tiny.toml"
    tiny.write_text('base = "case_i"\n[path]\nduration_s = 1.0\n')
    args = f"-m bench run --scenario {tiny} --solver reference --mode replay --profile mid"
    cmd = f"ulimit -f 8; exec {sys.executable} {args} --repeats 1 --out {out} --quiet"
    proc = subprocess.run(["bash", "-c", cmd], cwd=REPO, capture_output=True, text=True)
    assert proc.returncode == 2, proc.stderr
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith("error: ") and "File too large" in last and "--resume" in last
    again = subprocess.run(
        [sys.executable, "-m", "bench", "run", "--resume", "--out", str(out), "--quiet"],
        cwd=REPO,
        capture_output=True,
        text=True,
    )
    assert again.returncode == 0, again.stderr
    assert results_folder.verify(out) == []


# ---------------------------------------------------------------- options with bounds


@pytest.mark.parametrize(
    "argv, pattern",
    [
        (["run", "--scheduler", "127.0.0.1:notaport"], "--scheduler: expected [PROTOCOL://]"),
        (["run", "--scheduler", ""], "argument --scheduler: expected [PROTOCOL://]HOST:PORT"),
        (["run", "--scheduler", "tcp://host:70000"], "got 'tcp://host:70000'"),
        (["run", "--family", "random", "--seeds", "0-99999999"], "more than 1000 numbers"),
        (["run", "--family", "random", "--n", "21"], "--n 21: at most 20 joints"),
        (
            ["scenario", "--family", "random", "--seed", "0", "--n", "1000000", "--out", "x"],
            "argument --n: expected a number of joints in 2..20, got 1000000",
        ),
        (["run", "--formulation", ","], "--formulation: empty value ','"),
        (["dask-scaling", "--workers", "0"], "argument --workers: expected an integer in 2.."),
        (["dask-scaling", "--workers", "-1"], "argument --workers: expected an integer in 2.."),
        (["dask-scaling", "--suite", "nope"], "argument --suite: invalid choice: 'nope'"),
        (["dask-scaling", "--repeats", "0"], "argument --repeats: expected a positive integer"),
        (["work-precision", "--count", "0"], "--count must be in 1..10000, got 0"),
        (["overhead", "--solvers", "nope"], "--solvers nope: 'nope' matches no adapter"),
    ],
)
def test_bounded_options_are_one_line_naming_option_and_value(capsys, tmp_path, argv, pattern):
    argv = [str(tmp_path / a) if a == "x" else a for a in argv]
    out_dir = ["--out", str(tmp_path / "o")] if "run" in argv else []
    rc, _, err = run_cli(capsys, *argv, *out_dir)
    lines = err.strip().splitlines()
    assert rc == 2 and len(lines) == 1 and lines[0].startswith("error: "), err
    assert pattern in lines[0], lines[0]
    assert not (tmp_path / "o").exists() and not (tmp_path / "x").exists()


@pytest.mark.parametrize(
    "content",
    [b'a,b\n1,"2\n', b"\xff\xfe\x00binary", b"", b"x,y\n1,2\n"],
    ids=["unterminated-quote", "binary", "empty", "other-columns"],
)
def test_report_work_precision_not_a_summary_csv_is_one_line(capsys, tmp_path, content):
    (tmp_path / "jobs.parquet").write_bytes(b"")  # passes the results-folder check only
    wp = tmp_path / "wp.csv"
    wp.write_bytes(content)
    rc, _, err = run_cli(capsys, "report", str(tmp_path), "--work-precision", str(wp))
    assert rc == 2 and err.startswith("error: --work-precision") and err.count("\n") == 1, err
    assert str(wp) in err and "Traceback" not in err


def test_a_server_that_never_speaks_dask_fails_within_the_connect_timeout(capsys, tmp_path):
    """A local socket that accepts the connection and never answers: --connect-timeout
    bounds the whole handshake (it once hung forever)."""
    import socket
    import threading
    import time

    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(8)
    port = server.getsockname()[1]
    held: list[socket.socket] = []
    stop = threading.Event()

    def accept() -> None:
        server.settimeout(0.2)
        while not stop.is_set():
            try:
                held.append(server.accept()[0])
            except OSError:
                continue

    thread = threading.Thread(target=accept, daemon=True)
    thread.start()
    rcs: list[int] = []
    argv = [
        "run", "--scenario", "case_i", "--solver", "reference", "--mode", "replay",
        "--profile", "mid", "--scheduler", f"tcp://127.0.0.1:{port}",
        "--connect-timeout", "1", "--out", str(tmp_path / "o"), "--quiet",
    ]  # fmt: skip
    # in a thread of its own, so a hang fails the test after 30 s instead of holding it
    client = threading.Thread(target=lambda: rcs.append(cli.main(argv)), daemon=True)
    t0 = time.monotonic()
    client.start()
    client.join(30)
    took = time.monotonic() - t0
    stop.set()
    thread.join(5)
    for c in held:
        c.close()
    server.close()
    err = capsys.readouterr().err
    assert not client.is_alive(), f"still connecting after {took:.0f} s"
    assert held, "the client never connected: the test did not exercise the handshake"
    assert rcs == [2] and err.strip().splitlines()[-1].startswith("error: --scheduler tcp://")
    assert "no Dask" in err, err


def test_interleave_option_reaches_the_run_and_the_cluster_refuses_it(capsys, tmp_path):
    out = tmp_path / "run"
    sel = ["--suite", "quick", "--scenario", "case_i", "--solver", "reference,osqp"]
    sel += ["--profile", "mid", "--mode", "replay", "--repeats", "1", "--quiet"]
    rc, _, err = run_cli(capsys, "run", *sel, "--interleave", "--out", str(out))
    assert rc == 0, err
    import json

    meta = json.loads((out / "meta.json").read_text())
    assert meta["timing_protocol"]["order"] == "interleaved"
    rc, _, err = run_cli(
        capsys, "run", *sel, "--interleave", "--cluster", "local:1", "--out", str(tmp_path / "c")
    )
    assert rc == 2 and "--interleave" in err and len(err.strip().splitlines()) == 1
