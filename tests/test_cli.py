"""The CLI: every command runs once on a tiny case; every bad input ends in a one-line message with
exit code 2 (before any computation or output), a failed run in exit code 1; never a traceback."""
import argparse
import json
import subprocess
import sys
from pathlib import Path

import pytest

from leafspring.cli import build_parser, main
from leafspring.fem.spring import load_spring

LEAFSPRING = [sys.executable, "-c", "import sys; from leafspring.cli import main; sys.exit(main())"]
SYNTH = "leafspring.fem.surfaces:synthetic_point"
UNWRITABLE = "/sys/leafspring-test-out"  # sysfs: no new files, even for root


def _unwritable_available():
    import tempfile

    try:
        with tempfile.TemporaryFile(dir="/sys"):
            return False
    except OSError:
        return True


def run(capsys, argv):
    code = main(argv)
    cap = capsys.readouterr()
    assert "Traceback" not in cap.err, cap.err
    return code, cap.out, cap.err


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli")
    (d / "afile").write_text("not a folder\n")
    return d


# ---------------------------------------------------------------------------------------------
# every command once, tiny
# ---------------------------------------------------------------------------------------------

def test_every_command_runs_on_a_tiny_case(work, capsys):
    w = work / "ok"
    cases = [
        (["mesh", "--element-size", "0.04", "--out", f"{w}/mesh"], ["mesh.vtu"]),
        (["static", "--element-size", "0.04", "--out", f"{w}/static"], ["static.csv", "summary.json", "static.png"]),
        (["cyclic", "--element-size", "0.04", "--amplitude", "0.005", "--frequency", "15", "--cycles", "2",
          "--out", f"{w}/cyclic"], ["cyclic.csv", "summary.json", "loop.png"]),
        (["impact", "--element-size", "0.04", "--out", f"{w}/impact"], ["summary.json", "impact.png"]),
        (["sweep", "--amplitudes", "0.005", "0.01", "--frequencies", "2", "4", "--point-function", SYNTH,
          "--workers", "1", "--out", f"{w}/sweep"], ["surfaces.csv", "surfaces.json", "points"]),
        (["track", "--length", "100", "--out", f"{w}/track"], ["track.csv", "track.json", "track.png"]),
        (["ride", "--length", "60", "--out", f"{w}/ride"], ["ride.csv", "k1c1.csv", "summary.json"]),
        (["ride", "--length", "60", "--surfaces", f"{w}/sweep", "--out", f"{w}/ride-nl"], ["summary.json"]),
        (["ride-study", "--classes", "3", "--speeds", "10", "--length", "60", "--workers", "1",
          "--out", f"{w}/study"], ["study.csv", "study.json"]),
        (["make-campaign", "--effect", "none", "--model", "surrogate", "--grid", "small", "--out", f"{w}/camp"],
         ["campaign.toml", "spring.toml"]),
        (["simulate-campaign", f"{w}/camp", "--model", "surrogate", "--out", f"{w}/sim"], ["campaign.toml"]),
        (["diagnose", f"{w}/camp", "--model", "surrogate", "--no-plots", "--out", f"{w}/rep"],
         ["report.md", "report.json"]),
    ]
    for argv, files in cases:
        code, out, err = run(capsys, argv)
        assert code == 0, (argv, err)
        assert out.strip(), argv  # says what it did and where
        folder = Path(argv[argv.index("--out") + 1])
        for f in files:
            assert (folder / f).exists(), (argv, f)
    assert json.loads((w / "rep" / "report.json").read_text())["verdict"]


# ---------------------------------------------------------------------------------------------
# bad input: exit 2, one line, nothing computed or written
# ---------------------------------------------------------------------------------------------

BAD = [
    (["cyclic", "--amplitude", "-0.01", "--frequency", "5"], "--amplitude"),
    (["cyclic", "--amplitude", "0.01", "--frequency", "0"], "--frequency"),
    (["cyclic", "--amplitude", "0.01", "--frequency", "5", "--cycles", "0"], "--cycles"),
    (["cyclic", "--amplitude", "nan", "--frequency", "5"], "--amplitude"),
    (["static", "--element-size", "0"], "--element-size"),
    (["mesh", "--element-size", "-1"], "--element-size"),
    (["impact", "--preload", "-1"], "--preload"),
    (["impact", "--preload", "29420", "0"], "--preload"),
    (["sweep", "--amplitudes", "0.01:0.005:0.001"], "--amplitudes"),
    (["sweep", "--workers", "0"], "--workers"),
    (["sweep", "--point-function", "no.such.module:f"], "--point-function"),
    (["track", "--length", "0"], "--length"),
    (["track", "--n-lines", "0"], "--n-lines"),
    (["ride", "--speed", "0"], "--speed"),
    (["ride", "--dt=-1e-3"], "--dt"),
    (["ride", "--surfaces", "/no/such/sweep"], "--surfaces"),
    (["ride-study", "--classes", "7"], "--classes"),
    (["ride-study", "--speeds", "-5"], "--speeds"),
    (["ride-study", "--workers", "0"], "--workers"),
    (["make-campaign", "--effect", "no_such_effect"], "--effect"),
    (["make-campaign", "--effect", "none", "--noise", "-1"], "--noise"),
    (["diagnose", "/no/such/campaign"], "campaign.toml"),
    (["diagnose", "CAMP", "--folds", "1"], "--folds"),
    (["simulate-campaign", "/no/such/campaign"], "campaign.toml"),
]


@pytest.mark.parametrize("argv,names", BAD, ids=[" ".join(a) for a, _ in BAD])
def test_bad_input_exits_2_with_one_line_naming_the_option(work, capsys, argv, names):
    argv = [str(work / "no-campaign") if a == "CAMP" else a for a in argv]
    out = work / "never"
    code, _, err = run(capsys, argv + ["--out", str(out)])
    assert code == 2, err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "error:" in lines[0] and names in lines[0], err
    assert not out.exists()  # nothing computed, nothing written


OUT_COMMANDS = [
    ["static"], ["cyclic", "--amplitude", "0.005", "--frequency", "15"], ["impact"], ["mesh"],
    ["sweep", "--point-function", SYNTH], ["track"], ["ride"], ["ride-study"],
    ["make-campaign", "--effect", "none", "--model", "surrogate"],
]


@pytest.mark.parametrize("argv", OUT_COMMANDS, ids=[a[0] for a in OUT_COMMANDS])
def test_out_naming_an_existing_file_is_refused_up_front(work, capsys, argv):
    code, _, err = run(capsys, argv + ["--out", str(work / "afile")])
    assert code == 2 and "--out" in err and "file" in err, err
    assert (work / "afile").read_text() == "not a folder\n"


@pytest.mark.skipif(not _unwritable_available(), reason="no unwritable place to point --out at")
@pytest.mark.parametrize("argv", OUT_COMMANDS, ids=[a[0] for a in OUT_COMMANDS])
def test_out_on_an_unwritable_place_is_refused_up_front(capsys, argv):
    code, _, err = run(capsys, argv + ["--out", UNWRITABLE + "/sub"])
    assert code == 2 and "--out" in err and "cannot write" in err, err


def test_diagnose_and_simulate_refuse_an_existing_file_as_out(work, capsys):
    camp = work / "camp2"
    assert run(capsys, ["make-campaign", "--effect", "none", "--model", "surrogate", "--grid", "small",
                        "--out", str(camp)])[0] == 0
    for argv in (["diagnose", str(camp), "--model", "surrogate"], ["simulate-campaign", str(camp), "--model",
                                                                   "surrogate"]):
        code, _, err = run(capsys, argv + ["--out", str(work / "afile")])
        assert code == 2 and "--out" in err, err


def test_bad_spring_file_and_bad_campaign_are_bad_input(work, capsys):
    bad = work / "bad.toml"
    bad.write_text(load_spring().to_toml().replace("width = 0.12", "width = -0.12"))
    code, _, err = run(capsys, ["static", "--spring", str(bad), "--out", str(work / "o1")])
    assert code == 2 and "bad.toml" in err and "geometry.width" in err
    camp = work / "badcamp"
    camp.mkdir()
    (camp / "spring.toml").write_text(load_spring().to_toml())
    (camp / "s.csv").write_text("time_s,displacement_m,force_N\n0,0,0\n1,x,3\n")
    (camp / "campaign.toml").write_text('spring = "spring.toml"\n[[test]]\nname = "s"\nkind = "static"\n'
                                        'file = "s.csv"\n')
    code, _, err = run(capsys, ["diagnose", str(camp), "--model", "surrogate", "--out", str(work / "o2")])
    assert code == 2 and "s.csv" in err and "row 3" in err, err
    assert not (work / "o1").exists() and not (work / "o2").exists()


def test_a_failed_run_exits_1_and_keeps_what_finished(work, capsys):
    out = work / "impact-fail"
    code, _, err = run(capsys, ["impact", "--element-size", "0.04", "--preload", "29420", "1e8", "--out", str(out)])
    assert code == 1 and "29420" in err and "kept" in err, err
    assert (out / "impact_29420N.csv").exists() and (out / "summary.json").exists()
    assert [t["preload_N"] for t in json.loads((out / "summary.json").read_text())["tests"]] == [29420.0]


def test_unknown_spring_key_is_a_one_line_error_or_allowed_a_one_line_warning_no_traceback_anywhere(work):
    spring = work / "extra.toml"
    spring.write_text(load_spring().to_toml().replace("[geometry]", "[geometry]\ncolour = 'blue'"))
    p = subprocess.run(LEAFSPRING + ["mesh", "--spring", str(spring), "--out", str(work / "m")],
                       capture_output=True, text=True, timeout=120)
    err = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert p.returncode == 2 and len(err) == 1 and "geometry.colour: unknown key" in err[0], p.stderr
    assert not (work / "m").exists()
    p = subprocess.run(LEAFSPRING + ["mesh", "--spring", str(spring), "--allow-unknown-keys", "--out", str(work / "m")],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    warn = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(warn) == 1 and warn[0].startswith("leafspring: warning:") and "geometry.colour" in warn[0], p.stderr
    assert "UserWarning" not in p.stderr and ".py" not in p.stderr
    # and a bad input through the real entry point: no traceback, exit 2
    p = subprocess.run(LEAFSPRING + ["cyclic", "--amplitude", "-0.01", "--frequency", "5", "--out",
                                     str(work / "c")], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "Traceback" not in p.stderr and "--amplitude" in p.stderr


def test_debug_shows_the_traceback(work, capsys):
    code = main(["--debug", "static", "--element-size", "0", "--out", str(work / "d")])
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" in err and "--element-size" in err


# ---------------------------------------------------------------------------------------------
# help
# ---------------------------------------------------------------------------------------------

def _subparsers(parser):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return action.choices
    return {}


def test_every_option_of_every_command_has_help():
    parser = build_parser()
    missing = []
    for name, sub in {"leafspring": parser, **_subparsers(parser)}.items():
        for action in sub._actions:
            if isinstance(action, (argparse._SubParsersAction, argparse._HelpAction)):
                continue
            if not action.help or action.help == argparse.SUPPRESS:
                missing.append(f"{name} {'/'.join(action.option_strings) or action.dest}")
    assert not missing, missing


@pytest.mark.parametrize("command,outputs", [
    ("ride", ["ride.csv", "k1c1.csv", "summary.json", "ride_body.png"]),
    ("ride-study", ["study.csv", "study.json", "study_rms.png"]),
    ("track", ["track.csv", "track.json", "track.png"]),
    ("diagnose", ["report.md", "report.json", "heatmap.png", "loops.png"]),
])
def test_help_pages_describe_the_outputs(command, outputs):
    text = _subparsers(build_parser())[command].format_help()
    for o in outputs:
        assert o in text, (command, o)


def test_a_cyclic_run_failing_mid_way_keeps_its_finished_cycles(work, capsys, monkeypatch):
    from leafspring.fem.rig import cyclic as rig
    from leafspring.fem.solver.explicit import SimulationError

    real, calls = rig.run_in_pieces, []

    def third_cycle_blows_up(*a, **k):
        calls.append(1)
        if len(calls) == 3:
            raise SimulationError("NaN in the state at step 123 (t = 0.1 s) [injected by the test]")
        return real(*a, **k)

    monkeypatch.setattr(rig, "run_in_pieces", third_cycle_blows_up)
    out = work / "cyclic-fail"
    code, _, err = run(capsys, ["cyclic", "--element-size", "0.04", "--amplitude", "0.005", "--frequency", "15",
                                "--cycles", "4", "--out", str(out)])
    assert code == 1 and "cycle 3" in err and "NaN" in err and "2 finished cycle(s) are kept" in err, err
    s = json.loads((out / "summary.json").read_text())
    assert s["cycles"] == 2 and s["steady"] is False and len(s["per_cycle"]) == 2
    assert (out / "cyclic.csv").exists() and (out / "loop.png").exists()
