"""Property-based tests (hypothesis) of everything that reads user input: the spring reader, the
campaign reader and the CLI's argument parsing and checks. Whatever the input, the answer is a
valid result or the error type the user was promised (with a message), never another exception."""
import json
import math
import os
import shutil
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from leafspring.cli import UserError, build_parser, parse_and_check
from leafspring.fem.spring import SpringFileError, SpringSpec, load_spring, loads_spring
from leafspring.gap.campaign import Campaign, CampaignError, read_campaign

READER_SETTINGS = settings(max_examples=1000, deadline=None, suppress_health_check=list(HealthCheck))
REF = load_spring()


# ---------------------------------------------------------------------------------------------
# a tiny TOML writer (inline tables and arrays only), so any Python structure becomes a file
# ---------------------------------------------------------------------------------------------

def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(str(k))} = {toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(v)


def toml_doc(d: dict) -> str:
    return "\n".join(f"{json.dumps(str(k))} = {toml_value(v)}" for k, v in d.items()) + "\n"


scalars = st.one_of(st.booleans(), st.integers(min_value=-10**30, max_value=10**400),
                    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=8))
weird = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=3),
                                                     st.dictionaries(st.text(max_size=5), inner, max_size=3)),
                     max_leaves=6)


def near(x):
    """Plausible values around a reference value (often valid), or anything at all."""
    return st.one_of(st.floats(min_value=0.5 * x, max_value=1.5 * x) if x > 0 else st.floats(0.0, 0.05),
                     st.sampled_from([0, 0.0, -x, x, 2 * x]), weird)


@st.composite
def spring_structures(draw):
    base = {
        "material": {"youngs_modulus": REF.youngs_modulus, "poisson_ratio": REF.poisson_ratio, "density": REF.density},
        "geometry": {"width": REF.width, "clamp_length": REF.clamp_length, "camber": REF.camber},
        "contact": {"friction": REF.friction},
        "test": {"preload": REF.preload},
    }
    if draw(st.integers(0, 2)) == 0:  # a plausible spring: reference leaves, material/geometry varied
        doc = {sect: {k: draw(st.floats(0.8 * v, 1.2 * v)) if k in ("youngs_modulus", "density", "width",
                                                                     "preload", "friction") else v
                      for k, v in keys.items()} for sect, keys in base.items()}
        doc["leaf"] = [{"length": lf.length, "center_thickness": lf.center_thickness,
                        "tip_thickness": lf.tip_thickness, "liner_length": lf.liner_length} for lf in REF.leaves]
        return toml_doc(doc)
    doc = {}
    for sect, keys in base.items():
        mode = draw(st.sampled_from(["keep", "keep", "keep", "missing", "weird"]))
        if mode == "missing":
            continue
        if mode == "weird":
            doc[sect] = draw(weird)
            continue
        tab = {}
        for k, v in keys.items():
            choice = draw(st.sampled_from(["ref", "ref", "near", "missing"]))
            if choice == "ref":
                tab[k] = v
            elif choice == "near":
                tab[k] = draw(near(v))
        if draw(st.booleans()):
            tab.update(draw(st.dictionaries(st.text(min_size=1, max_size=6), scalars, max_size=2)))
        doc[sect] = tab
    n = draw(st.integers(0, 4))
    leaves = []
    for i in range(n):
        lf = REF.leaves[min(i, REF.n_leaves - 1)]
        leaf = {"length": draw(near(lf.length)), "center_thickness": draw(near(lf.center_thickness)),
                "tip_thickness": draw(near(lf.tip_thickness))}
        if draw(st.booleans()):
            leaf["liner_length"] = draw(near(0.04))
        if draw(st.integers(0, 9)) == 0:
            del leaf[draw(st.sampled_from(sorted(leaf)))]
        if draw(st.integers(0, 9)) == 0:
            leaf["extra"] = draw(scalars)
        leaves.append(leaf)
    if n or draw(st.booleans()):
        doc["leaf"] = leaves if draw(st.integers(0, 9)) else draw(weird)
    if draw(st.integers(0, 9)) == 0:
        doc[draw(st.text(min_size=1, max_size=6))] = draw(weird)
    return toml_doc(doc)


@st.composite
def mutated_reference(draw):
    text = REF.to_toml()
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(text)))
        j = min(len(text), i + draw(st.integers(0, 6)))
        text = text[:i] + draw(st.text(max_size=4)) + text[j:]
    return text


spring_texts = st.one_of(spring_structures(), spring_structures(), mutated_reference(), st.text(max_size=60))


def _check_spring(text):
    with warnings.catch_warnings():
        warnings.simplefilter("error", category=DeprecationWarning)
        warnings.simplefilter("ignore", category=UserWarning)  # e.g. a liner on leaf 1 is ignored with a warning
        try:
            spec = loads_spring(text, source="prop.toml")
        except SpringFileError as exc:
            assert str(exc).startswith("prop.toml"), exc  # names the file
            return None
    assert isinstance(spec, SpringSpec)
    assert spec.n_leaves >= 1 and all(math.isfinite(v) for v in (spec.youngs_modulus, spec.preload, spec.width))
    assert loads_spring(spec.to_toml()) == spec  # a valid result round-trips
    return spec


@READER_SETTINGS
@given(spring_texts)
def test_spring_reader_gives_a_spring_or_a_spring_file_error(text):
    _check_spring(text)


def test_spring_strategy_reaches_valid_springs():
    # the generator above is not all noise: it produces valid springs too (so both branches are tested)
    found = []

    @settings(max_examples=200, deadline=None, suppress_health_check=list(HealthCheck))
    @given(spring_structures())
    def probe(text):
        if _check_spring(text) is not None:
            found.append(1)

    probe()
    assert found


def test_spring_file_that_is_unreadable_is_a_spring_file_error(tmp_path):
    for bad in (tmp_path, tmp_path / "missing.toml", "a\0b.toml"):
        with pytest.raises(SpringFileError):
            load_spring(bad)
    (tmp_path / "bin.toml").write_bytes(b"\xff\xfe\x00binary")
    with pytest.raises(SpringFileError, match="UTF-8"):
        load_spring(tmp_path / "bin.toml")


# ---------------------------------------------------------------------------------------------
# campaign reader
# ---------------------------------------------------------------------------------------------

FILE_NAMES = ["a.csv", "b.csv", "missing.csv", "sub", ".", "spring.toml", "campaign.toml", "a\u0000.csv"]
NUMBER_CELLS = ["0", "1", "2.5", "-3", "1e-3", "nan", "inf", "-inf", "1e400", "", " ", "x", "0x10", "1,2"]
HEADERS = ["time_s,displacement_m,force_N", "time_s,acceleration_m_per_s2", "time_s,acceleration_m_per_s2,"
           "hammer_force_N", "time_s,force_N,displacement_m", "", "time_s"]


@st.composite
def csv_texts(draw):
    header = draw(st.one_of(st.sampled_from(HEADERS), st.text(max_size=20)))
    n_rows = draw(st.integers(0, 4))
    rows, t = [], 0.0
    for _ in range(n_rows):
        ncol = draw(st.integers(1, 4))
        cells = []
        for j in range(ncol):
            if j == 0 and draw(st.integers(0, 3)):
                t += draw(st.sampled_from([0.01, 0.5, 0.0, -0.1]))
                cells.append(repr(t))
            else:
                cells.append(draw(st.one_of(st.sampled_from(NUMBER_CELLS), st.floats().map(repr),
                                            st.text(max_size=5))))
        rows.append(",".join(cells))
    text = "\n".join([header] + rows) + draw(st.sampled_from(["", "\n", "\n\n"]))
    return text.encode("utf-8", "surrogatepass") if draw(st.integers(0, 19)) else b"\xff\xfe garbage"


@st.composite
def manifest_entries(draw):
    e = {}
    for key, strat in (("name", st.one_of(st.sampled_from(["t1", "t2", "t1"]), scalars)),
                       ("kind", st.one_of(st.sampled_from(["static", "cyclic", "impact"]), scalars)),
                       ("file", st.one_of(st.sampled_from(FILE_NAMES), scalars)),
                       ("preload", st.one_of(st.sampled_from([29420.0, 0.0, -1.0, 1]), scalars)),
                       ("amplitude", st.one_of(st.sampled_from([0.01, 0.0, -0.01]), scalars)),
                       ("frequency", st.one_of(st.sampled_from([5.0, 0.0]), scalars))):
        if draw(st.integers(0, 4)):
            e[key] = draw(strat)
    if draw(st.integers(0, 5)) == 0:
        e["extra_key"] = draw(weird)
    return e


VALID_STATIC = b"time_s,displacement_m,force_N\n0,0,0\n1,0.01,100\n2,0.02,200\n"
VALID_IMPACT = b"time_s,acceleration_m_per_s2,hammer_force_N\n0,0,0\n0.001,2.5,100\n0.002,-1,0\n"


@st.composite
def campaigns(draw):
    if draw(st.integers(0, 3)) == 0:  # a plausible campaign, one thing at most changed
        tests = [{"name": "s", "kind": "static", "file": "a.csv"},
                 {"name": "i", "kind": "impact", "file": "b.csv", "preload": 29420.0}]
        if draw(st.booleans()):
            e = draw(st.sampled_from(tests))
            e[draw(st.sampled_from(["name", "kind", "file", "preload", "amplitude"]))] = draw(scalars)
        a = VALID_STATIC if draw(st.integers(0, 2)) else draw(csv_texts())
        return toml_doc({"spring": "spring.toml", "test": tests}), REF.to_toml(), a, VALID_IMPACT
    manifest = {}
    if draw(st.integers(0, 9)):
        manifest["spring"] = draw(st.one_of(st.sampled_from(["spring.toml", "spring.toml", "nope.toml", "sub",
                                                             "a.csv", "x\u0000"]), scalars))
    if draw(st.integers(0, 9)):
        manifest["test"] = draw(st.lists(manifest_entries(), min_size=0, max_size=4)) if draw(st.integers(0, 9)) \
            else draw(weird)
    if draw(st.booleans()):
        manifest["description"] = draw(scalars)
    manifest_text = toml_doc(manifest) if draw(st.integers(0, 19)) else draw(st.text(max_size=30))
    spring_text = REF.to_toml() if draw(st.integers(0, 4)) else draw(mutated_reference())  # (reader tested above)
    return manifest_text, spring_text, draw(csv_texts()), draw(csv_texts())


def _write(root: Path, manifest_text, spring_text, a_csv, b_csv):
    (root / "sub").mkdir(exist_ok=True)
    (root / "campaign.toml").write_text(manifest_text, encoding="utf-8", errors="surrogatepass")
    (root / "spring.toml").write_text(spring_text, encoding="utf-8", errors="surrogatepass")
    (root / "a.csv").write_bytes(a_csv)
    (root / "b.csv").write_bytes(b_csv)


def _read_checked(root: Path, case):
    """read_campaign of ``case`` written to ``root``: a checked Campaign, or None after a CampaignError."""
    _write(root, *case)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", category=UserWarning)
        try:
            camp = read_campaign(root)
        except CampaignError as exc:
            assert str(root) in str(exc) or "campaign" in str(exc)
            return None
    assert isinstance(camp, Campaign) and camp.tests
    for t in camp.tests:
        assert np.all(np.diff(t.time) > 0) and np.all(np.isfinite(t.time))
        rec = t.acceleration if t.kind == "impact" else t.force
        assert rec is not None and np.all(np.isfinite(rec)) and len(rec) == len(t.time)
    return camp


def test_campaign_reader_gives_a_campaign_or_a_campaign_error():
    # one folder, its files rewritten per example; in memory where there is a tmpfs (1000 examples)
    fast = "/dev/shm" if Path("/dev/shm").is_dir() and os.access("/dev/shm", os.W_OK) else None
    root = Path(tempfile.mkdtemp(prefix="ls-camp-", dir=fast))
    valid = []

    @READER_SETTINGS
    @given(campaigns())
    def check(case):
        if _read_checked(root, case) is not None:
            valid.append(1)

    try:
        check()
    finally:
        shutil.rmtree(root)
    assert valid  # both branches were exercised


# ---------------------------------------------------------------------------------------------
# CLI argument parsing and checks (no computation: parse_and_check only)
# ---------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def places(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli")
    (d / "file").write_text("x")
    (d / "dir").mkdir()
    (d / "bad.toml").write_text("[material\n")
    (d / "spring.toml").write_text(REF.to_toml())
    camp = d / "camp"
    camp.mkdir()
    (camp / "spring.toml").write_text(REF.to_toml())
    (camp / "s.csv").write_text("time_s,displacement_m,force_N\n0,0,0\n1,0.01,100\n2,0.02,200\n")
    (camp / "campaign.toml").write_text('spring = "spring.toml"\n[[test]]\nname = "s"\nkind = "static"\n'
                                        'file = "s.csv"\n')
    surf = d / "surf"
    surf.mkdir()
    from leafspring.fem.surfaces.sweep import run_sweep
    from leafspring.fem.surfaces.synthetic import synthetic_point

    run_sweep(None, [0.005, 0.01], [2.0, 4.0], surf, point_fn=synthetic_point, workers=1)
    snapshot = sorted(str(p) for p in d.rglob("*"))
    return d, snapshot


NUM = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr),
                st.integers(-5, 10**6).map(str), st.sampled_from(["0", "-1", "1e-3", "0.01", "5", "nan", "x", ""]),
                st.text(max_size=4))
INT = st.one_of(st.integers(-3, 10).map(str), st.sampled_from(["0", "1.5", "x", ""]))
WORD = st.one_of(st.sampled_from(["auto", "fe", "surrogate", "vtu", "xdmf", "none", "series_compliance",
                                  "full", "small"]), st.text(max_size=6))

COMMANDS = {
    "mesh": {"--element-size": NUM, "--format": WORD},
    "static": {"--element-size": NUM},
    "cyclic": {"--amplitude": NUM, "--frequency": NUM, "--cycles": INT, "--preload": NUM, "--element-size": NUM,
               "--export-vtk": None},
    "impact": {"--preload": st.lists(NUM, min_size=1, max_size=3), "--element-size": NUM, "--export-vtk": None},
    "sweep": {"--amplitudes": st.lists(st.one_of(NUM, st.sampled_from(["0.005:0.015:0.005", "1:0:1", "a:b:c",
                                                                       "0.1:0.2:0.03", "1:2"])), min_size=1,
                                       max_size=3),
              "--frequencies": st.lists(NUM, min_size=1, max_size=3), "--workers": INT, "--cycles": INT,
              "--element-size": NUM, "--point-function": st.sampled_from(
                  ["leafspring.fem.surfaces:synthetic_point", "nope:x", "x", "leafspring.fem.surfaces:nothing",
                   ":", "leafspring.io:write_json"])},
    "track": {"--track-class": INT, "--length": NUM, "--seed": INT, "--n-lines": INT, "--one-sided": None},
    "ride": {"--speed": NUM, "--track-class": INT, "--length": NUM, "--dt": NUM, "--k1": NUM, "--c1": NUM,
             "--linear": None, "--bump": None, "--seed": INT},
    "ride-study": {"--speeds": st.lists(NUM, min_size=1, max_size=2), "--classes": st.lists(INT, min_size=1,
                                                                                          max_size=2),
                   "--workers": INT, "--length": NUM, "--dt": NUM, "--k1": NUM, "--linear": None},
    "make-campaign": {"--effect": WORD, "--param": st.one_of(NUM, st.sampled_from(["stiffness=8e7", "a=b", "=1"])),
                      "--noise": NUM, "--seed": INT, "--grid": WORD, "--model": WORD, "--element-size": NUM},
    "simulate-campaign": {"--model": WORD, "--element-size": NUM},
    "diagnose": {"--folds": INT, "--workers": INT, "--model": WORD, "--element-size": NUM, "--no-plots": None},
}
SPRING_CMDS = {"mesh", "static", "cyclic", "impact", "sweep", "make-campaign", "simulate-campaign"}
CAMPAIGN_CMDS = {"simulate-campaign", "diagnose"}
REQUIRED = {"cyclic": ("--amplitude", "--frequency"), "make-campaign": ("--effect",)}


@st.composite
def argvs(draw, root: Path):
    cmd = draw(st.sampled_from(sorted(COMMANDS)))
    argv = [cmd]
    if cmd in CAMPAIGN_CMDS:
        argv.append(str(draw(st.sampled_from([root / "camp", root / "nothing", root / "file", root / "dir"]))))
    for opt, strat in COMMANDS[cmd].items():
        if opt not in REQUIRED.get(cmd, ()) and draw(st.integers(0, 2)) == 0:
            continue
        if strat is None:
            argv.append(opt)
            continue
        v = draw(strat)
        argv += [opt] + (v if isinstance(v, list) else [v])
    if cmd in SPRING_CMDS and draw(st.booleans()):
        argv += ["--spring", str(draw(st.sampled_from([root / "spring.toml", root / "bad.toml", root / "none.toml",
                                                       root / "dir"])))]
    if cmd in ("ride", "ride-study") and draw(st.booleans()):
        argv += ["--surfaces", str(draw(st.sampled_from([root / "surf", root / "none", root / "file"])))]
    if draw(st.integers(0, 9)):
        argv += ["--out", str(draw(st.sampled_from([root / "new" / "out", root / "file", root / "dir", "/sys/ls-out",
                                                    root / "file" / "below"])))]
    return argv


def test_cli_parsing_and_checks_never_raise_unpromised_errors(places, capsys):
    root, snapshot = places
    parser = build_parser()

    @settings(max_examples=1000, deadline=None, suppress_health_check=list(HealthCheck))
    @given(argvs(root))
    def check(argv):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", category=UserWarning)
            try:
                parse_and_check(argv, parser)
            except SystemExit as exc:
                assert exc.code == 2, argv  # argparse's usage errors
            except (UserError, SpringFileError, CampaignError) as exc:
                assert str(exc), argv
        capsys.readouterr()

    check()
    # the checks write nothing: the folder holds exactly what the fixture made
    assert sorted(str(p) for p in root.rglob("*")) == snapshot
