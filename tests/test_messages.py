"""User-facing messages say what is wrong in plain numbers and units, and suggest only what works."""
import pytest

from leafspring.cli import build_parser, main
from leafspring.fem.spring import load_spring


def _err(capsys):
    err = capsys.readouterr().err
    assert "Traceback" not in err, err
    return err


def test_campaign_time_error_prints_plain_numbers_with_file_and_rows(tmp_path):
    """A time column that steps back names file, rows and column and prints the times as numbers,
    not as numpy reprs (np.float64(...))."""
    from leafspring.gap.campaign import CampaignError, read_campaign

    (tmp_path / "spring.toml").write_text(load_spring().to_toml())
    (tmp_path / "s.csv").write_text("time_s,displacement_m,force_N\n0.06,0,0\n0.06312358597,1e-3,10\n"
                                    "0.06187358597,2e-3,20\n")
    (tmp_path / "campaign.toml").write_text('spring = "spring.toml"\n[[test]]\nname = "s"\nkind = "static"\n'
                                            'file = "s.csv"\n')
    with pytest.raises(CampaignError) as ei:
        read_campaign(tmp_path)
    msg = str(ei.value)
    assert "s.csv: row 4, column 1 (time_s): time 0.06187358597 s is not after 0.06312358597 s of row 3" in msg
    assert "np." not in msg and "float64" not in msg


def test_output_rate_suggestions_are_accepted(tmp_path, capsys):
    """--output-rate 30.303 (1/dt = 1000 Hz) was refused with the suggestion 30.303 itself; every rate
    now suggested is accepted by the same check."""
    from leafspring.vehicle.ride import nearest_output_rates, output_stride

    code = main(["ride", "--length", "60", "--output-rate", "30.303", "--out", str(tmp_path / "r")])
    err = _err(capsys)
    assert code == 2 and "e.g. 30.303)" not in err and "--output-rate 30.3030303" in err, err
    assert "--output-rate 31.25" in err, err
    for rate, dt in ((30.303, 1e-3), (300.0, 1e-3), (7.0, 2e-3), (0.3, 3e-4), (999.0, 1e-3)):
        sug = nearest_output_rates(rate, dt)
        assert sug, (rate, dt)
        for r in sug:
            # each suggestion, as printed (%.12g), passes the check the CLI applies
            assert output_stride(float(f"{r:.12g}"), dt) >= 1, (rate, dt, r)
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize("argv", [["--debug", "static"], ["static", "--debug"], ["-v", "static"],
                                  ["static", "-v"]])
def test_debug_and_verbose_are_accepted_before_and_after_the_subcommand(argv):
    args = build_parser().parse_args(argv + ["--out", "x"])
    assert args.command == "static"
    assert (args.debug, args.verbose) == ("--debug" in argv, "-v" in argv)


def test_every_subcommand_takes_debug_after_its_name():
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    for name, p in sub.choices.items():
        assert any("--debug" in a.option_strings for a in p._actions), name


def test_interrupted_static_run_says_nothing_was_written(tmp_path, capsys, monkeypatch):
    """SIGINT during the FE run of 'static': nothing is written, and the message says so (it used to say
    'finished results are kept')."""
    import leafspring.fem.rig as rig

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(rig, "static_test", interrupted)
    out = tmp_path / "st"
    code = main(["static", "--element-size", "0.04", "--out", str(out)])
    err = _err(capsys)
    assert code == 130 and "interrupted; nothing was written" in err, err
    assert "finished results are kept" not in err
    assert not out.exists() or not any(out.iterdir())


def test_interrupted_run_names_the_files_it_kept(tmp_path, capsys, monkeypatch):
    """An interrupt after some results were written names exactly those files."""
    import leafspring.fem.rig.plots as plots

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(plots, "plot_static", interrupted)  # after static.csv and summary.json
    out = tmp_path / "st"
    code = main(["static", "--element-size", "0.04", "--out", str(out)])
    err = _err(capsys)
    assert code == 130, err
    assert f"interrupted; kept {out / 'static.csv'}, {out / 'summary.json'}" in err, err
    assert sorted(p.name for p in out.iterdir()) == ["static.csv", "summary.json"]


def test_amplitude_above_the_preload_deflection_says_metres(tmp_path, capsys):
    code = main(["cyclic", "--element-size", "0.04", "--amplitude", "5", "--frequency", "5", "--cycles", "1",
                 "--out", str(tmp_path / "c")])
    err = _err(capsys)
    assert code == 2, err
    assert "--amplitude 5 m (SI units: metres; 5 mm is 0.005) is not below the preload deflection 0.0" in err, err
    assert not (tmp_path / "c").exists()


def test_report_parameter_has_no_dash_unit_and_shows_its_interval():
    """report.md printed 'mu = 0.3596 -.': a dimensionless unit '-' and a missing interval rendered as
    garbage. Now: the unit only when it has one, the interval only when known."""
    from leafspring.gap.report import _param_text

    assert _param_text("mu", 0.35961, "-") == "mu = 0.3596"
    assert _param_text("mu", 0.35961, "-", [0.3412, 0.3781]) == "mu = 0.3596 (0.3412..0.3781)"
    assert _param_text("stiffness", 6.0e7, "N/m", [5.5e7, 6.6e7]) == "stiffness = 6e+07 N/m (5.5e+07..6.6e+07 N/m)"
    assert _param_text("stiffness", 6.0e7, "N/m", [float("nan"), 6.6e7]) == "stiffness = 6e+07 N/m"


def test_report_md_verdict_line_has_no_dangling_unit(tmp_path):
    """The verdict line of a real report of a friction campaign (surrogate rig) reads 'mu = <value>' followed
    by its interval or nothing, never 'mu = 0.3596 -.'."""
    import re

    from leafspring.gap.campaign import read_campaign
    from leafspring.gap.diagnose import diagnose
    from leafspring.gap.model import SurrogateRig
    from leafspring.gap.report import write_report
    from leafspring.gap.synth import make_campaign

    rig = SurrogateRig(load_spring())
    out = tmp_path / "camp"
    make_campaign(rig.spring, out, rig, rig.surrogate, effect="friction_coefficient", params={"mu": 0.36},
                  noise=0.002, seed=11, grid="small")
    res = diagnose(read_campaign(out), rig, rig.surrogate, effects=("friction_coefficient", "force_gain"))
    assert res["verdict"] == "friction_coefficient"
    write_report(res, tmp_path / "rep", figures=False)
    md = (tmp_path / "rep" / "report.md").read_text()
    line = next(ln for ln in md.splitlines() if ln.startswith("**friction_coefficient**"))
    assert " -." not in line and "- ." not in line, line
    assert re.search(r": mu = [0-9.]+( \([0-9.]+\.\.[0-9.]+\))?\. Held-out gap", line), line


def test_make_campaign_shows_what_it_does_from_the_start(tmp_path, capsys, monkeypatch):
    """make-campaign was silent while it computed the FE records for the surrogate fit (about 37 s): now a
    status line comes first, then the FE records under a bar of their own, then the fit, then the campaign."""
    import leafspring.gap.model as model
    from leafspring.gap.model import SurrogateRig

    calls = []

    class FakeFE(SurrogateRig):  # the surrogate posing as the cached FE: same interface, no FE cost
        name = "fe"

        def missing(self, jobs):
            return list(jobs)

        def prefetch(self, jobs, workers=None, progress=None):
            calls.append(("prefetch", len(jobs)))
            for _ in jobs:
                progress.update(1)
            return len(jobs)

        def record(self, cond, friction=None, fixture_mass=0.0):
            calls.append(("record", cond["name"]))
            return super().record(cond, friction, fixture_mass)

    monkeypatch.setattr(model, "make_rig", lambda spring, *a, **k: FakeFE(spring))
    code = main(["make-campaign", "--effect", "friction_coefficient", "--param", "mu=0.35", "--grid", "small",
                 "--out", str(tmp_path / "c")])
    err = _err(capsys)
    assert code == 0, err
    assert calls[0] == ("prefetch", 14), calls  # 7 nominal records (surrogate fit) + 7 at mu 0.35, before any record
    lines = [ln for ln in err.replace("\r", "\n").splitlines() if ln.strip()]
    keys = ("make-campaign: 7 tests (small grid), effect friction_coefficient, fe model", "FE records to compute",
            "FE records [", "fitting the surrogate", "make-campaign [")
    first = [next(i for i, ln in enumerate(lines) if key in ln) for key in keys]
    assert first == sorted(first) and first[0] == 0, lines


def test_make_campaign_and_diagnose_help_list_every_effect_parameter(capsys):
    """make-campaign --help sent the user to diagnose --help for the effects, which listed no parameter
    names; both now list each effect with its parameters' names, units, ranges and no-effect values."""
    from leafspring.gap.effects import EFFECTS, OUTSIDE

    helps = {}
    for cmd in ("make-campaign", "diagnose"):
        with pytest.raises(SystemExit):
            main([cmd, "--help"])
        helps[cmd] = capsys.readouterr().out
    assert "see 'diagnose --help'" not in helps["make-campaign"]
    for cmd, text in helps.items():
        defs = list(EFFECTS.values()) + (list(OUTSIDE.values()) if cmd == "make-campaign" else [])
        for d in defs:
            assert f"  {d.name}: " in text, (cmd, d.name)
            for p in d.params:
                name = f"--param {p.name}=VALUE" if cmd == "make-campaign" else p.name
                unit = "-, dimensionless" if p.unit == "-" else p.unit
                assert f"{name} [{unit}] {p.lo:g}..{p.hi:g}, no effect:" in text, (cmd, d.name, p.name)
