"""Campaign reader/writer: round trip, and every kind of bad file named with path, row, column."""
import numpy as np
import pytest

from leafspring.fem.spring import load_spring
from leafspring.gap.campaign import CampaignError, RigTest, read_campaign, write_campaign


def _write(tmp_path):
    t = np.linspace(0.0, 1.0, 11)
    tests = [RigTest("static", "static", t, displacement=t * 0.01, force=t * 3e4, preload=6e4),
             RigTest("cyc", "cyclic", t, displacement=np.sin(t), force=np.cos(t), preload=6e4, amplitude=0.01,
                     frequency=5.0),
             RigTest("imp", "impact", t, acceleration=np.sin(3 * t), hammer_force=t, preload=3e4)]
    write_campaign(tmp_path, load_spring(), tests, description="unit test")
    return tests


def test_roundtrip(tmp_path):
    tests = _write(tmp_path)
    c = read_campaign(tmp_path)
    assert [t.name for t in c.tests] == ["static", "cyc", "imp"]
    assert c.spring == load_spring() and c.description == "unit test"
    np.testing.assert_allclose(c.test("cyc").force, tests[1].force, rtol=1e-9)
    assert c.test("cyc").amplitude == 0.01 and c.test("cyc").frequency == 5.0
    np.testing.assert_allclose(c.test("imp").hammer_force, tests[2].hammer_force, rtol=1e-9, atol=1e-12)


def test_unknown_keys_and_extra_columns_are_ignored(tmp_path):
    _write(tmp_path)
    m = tmp_path / "campaign.toml"
    m.write_text(m.read_text().replace('kind = "static"', 'kind = "static"\noperator = "A. N. Other"'))
    f = tmp_path / "static.csv"
    lines = f.read_text().splitlines()
    f.write_text("\n".join([lines[0] + ",temperature_C"] + [ln + ",21.0" for ln in lines[1:]]) + "\n")
    c = read_campaign(tmp_path)
    assert c.test("static").extra == {"operator": "A. N. Other"}


def _bad(tmp_path, *needles):
    with pytest.raises(CampaignError) as ei:
        read_campaign(tmp_path)
    msg = str(ei.value)
    for n in needles:
        assert n in msg, msg
    return msg


def test_non_numeric_cell(tmp_path):
    _write(tmp_path)
    f = tmp_path / "cyc.csv"
    lines = f.read_text().splitlines()
    cells = lines[4].split(",")
    cells[2] = "n/a"
    lines[4] = ",".join(cells)
    f.write_text("\n".join(lines) + "\n")
    _bad(tmp_path, "cyc.csv", "row 5", "column 3", "force_N", "'n/a'", "not a number")


def test_missing_value(tmp_path):
    _write(tmp_path)
    f = tmp_path / "static.csv"
    lines = f.read_text().splitlines()
    lines[3] = lines[3].rsplit(",", 1)[0] + ","
    f.write_text("\n".join(lines) + "\n")
    _bad(tmp_path, "static.csv", "row 4", "column 3", "missing value")


def test_time_not_increasing(tmp_path):
    _write(tmp_path)
    f = tmp_path / "imp.csv"
    lines = f.read_text().splitlines()
    lines[3], lines[4] = lines[4], lines[3]
    f.write_text("\n".join(lines) + "\n")
    _bad(tmp_path, "imp.csv", "row 5", "time_s", "strictly increasing")


def test_wrong_header(tmp_path):
    _write(tmp_path)
    f = tmp_path / "cyc.csv"
    f.write_text(f.read_text().replace("time_s,displacement_m,force_N", "t,x,F", 1))
    _bad(tmp_path, "cyc.csv", "row 1", "time_s,displacement_m,force_N")


def test_manifest_errors(tmp_path):
    _write(tmp_path)
    m = tmp_path / "campaign.toml"
    good = m.read_text()
    m.write_text(good.replace('kind = "cyclic"', 'kind = "sweep"'))
    _bad(tmp_path, "campaign.toml", "'cyc'", "static, cyclic, impact")
    m.write_text(good.replace("amplitude = 0.01\n", ""))
    _bad(tmp_path, "'cyc'", "amplitude", "missing")
    m.write_text(good.replace("frequency = 5.0", 'frequency = "fast"'))
    _bad(tmp_path, "frequency", "finite number")
    m.write_text(good.replace('file = "imp.csv"', 'file = "nothere.csv"'))
    _bad(tmp_path, "nothere.csv", "not found")
    m.write_text(good.replace('spring = "spring.toml"', 'spring = "other.toml"'))
    _bad(tmp_path, "other.toml")
    m.unlink()
    _bad(tmp_path, "campaign.toml", "not found")


def test_cli_prints_campaign_error_without_traceback(tmp_path, capsys):
    from leafspring.cli import main

    _write(tmp_path)
    (tmp_path / "cyc.csv").write_text("time_s,displacement_m,force_N\n0,0,0\n1,x,1\n")
    rc = main(["diagnose", str(tmp_path), "--out", str(tmp_path / "rep"), "--model", "surrogate"])
    err = capsys.readouterr().err
    assert rc == 2 and "row 3, column 2" in err and "Traceback" not in err  # bad input
    assert not (tmp_path / "rep" / "report.json").exists()
