"""Spring files: the default loads; every kind of bad input is named with file, key and fix."""
import warnings

import numpy as np
import pytest

from leafspring.fem.spring import SpringFileError, default_spring_path, load_spring, loads_spring

GOOD = default_spring_path().read_text()


def test_default_spring_values():
    s = load_spring()
    assert s.n_leaves == 3
    assert s.youngs_modulus == 206.0e9 and s.preload == 63743.2 and s.friction == 0.3
    assert [lf.length for lf in s.leaves] == [1.2, 1.1, 1.0]
    assert s.leaves[0].liner_length == 0.0 and s.leaves[1].liner_length == 0.04
    # thickness law: clipped at the tip, h0 in the clamp, h0*sqrt(s/l) between
    l = s.half_free_length(0)
    assert s.thickness(0, 0.0) == pytest.approx(0.012)
    assert s.thickness(0, l) == pytest.approx(0.028)
    assert s.thickness(0, 0.5 * l) == pytest.approx(0.028 * np.sqrt(0.5))


def test_roundtrip_and_hash():
    s = load_spring()
    s2 = loads_spring(s.to_toml())
    assert s2 == s and s2.content_hash() == s.content_hash()
    assert s.with_friction(0.0).content_hash() != s.content_hash()


def _bad(text, *needles):
    with pytest.raises(SpringFileError) as ei:
        loads_spring(text, source="bad.toml")
    msg = str(ei.value)
    assert "bad.toml" in msg
    for n in needles:
        assert n in msg, msg
    return msg


def test_missing_key():
    _bad(GOOD.replace("density = 7850.0", ""), "material.density", "missing")


def test_missing_section():
    _bad(GOOD.replace("[contact]\nfriction = 0.3", ""), "[contact]")


def test_wrong_type():
    _bad(GOOD.replace("width = 0.120", 'width = "wide"'), "geometry.width", "str")


def test_negative_thickness():
    _bad(GOOD.replace("center_thickness = 0.028     # m", "center_thickness = -0.028"), "leaf[1].center_thickness",
         "> 0")


def test_leaf_not_shorter():
    _bad(GOOD.replace("length = 1.100", "length = 1.300"), "leaf[2].length", "shorter")


def test_tip_above_centre():
    _bad(GOOD.replace("tip_thickness = 0.012", "tip_thickness = 0.030"), "leaf[1].tip_thickness", "center_thickness")


def test_liner_too_long():
    _bad(GOOD.replace("liner_length = 0.040", "liner_length = 0.900", 1), "leaf[2].liner_length", "half-leaf")


def test_negative_friction():
    _bad(GOOD.replace("friction = 0.3", "friction = -0.1"), "contact.friction", ">= 0")


def test_bad_toml_syntax():
    _bad(GOOD.replace("[material]", "[material"), "not valid TOML")


def test_unknown_key_is_an_error_unless_allowed():
    _bad(GOOD.replace("[contact]", "[contact]\ncolour = 3"), "contact.colour", "unknown key", "known: friction",
         "--allow-unknown-keys")
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        s = loads_spring(GOOD.replace("[contact]", "[contact]\ncolour = 3"), source="x.toml", allow_unknown_keys=True)
    assert s == load_spring() and any("contact.colour" in str(x.message) for x in w)


def test_a_typo_in_an_optional_leaf_key_is_an_error_with_a_suggestion(tmp_path, capsys):
    """liner_lenght used to warn and run a spring without that liner; now it is an error naming file, key
    and the nearest known key, exit code 2 and one line on the CLI; --allow-unknown-keys restores the warning."""
    from leafspring.cli import main

    typo = GOOD.replace("liner_length = 0.04", "liner_lenght = 0.04", 1)
    assert typo != GOOD
    f = tmp_path / "typo.toml"
    f.write_text(typo)
    with pytest.raises(SpringFileError) as ei:
        load_spring(f)
    assert f"{f}: leaf[2].liner_lenght: unknown key; did you mean 'liner_length'?" in str(ei.value)
    code = main(["mesh", "--spring", str(f), "--element-size", "0.04", "--out", str(tmp_path / "m")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "leaf[2].liner_lenght" in err[0] and "'liner_length'" in err[0], err
    assert not (tmp_path / "m").exists()
    code = main(["mesh", "--spring", str(f), "--element-size", "0.04", "--allow-unknown-keys", "--out",
                 str(tmp_path / "m")])
    err = capsys.readouterr().err
    assert code == 0 and "warning" in err and "leaf[2].liner_lenght" in err and "ignored" in err, err


@pytest.mark.parametrize("section, line, known", [
    ("", "colour = 3\n", "damping"),            # a top-level key (none close: the known sections are listed)
    ("[material]", "youngs_modulos = 2e11", "youngs_modulus"),
    ("[damping]", "raito = 0.01", "ratio"),
])
def test_unknown_keys_of_every_section_suggest_the_nearest(section, line, known):
    text = line + GOOD if not section else GOOD.replace(section, f"{section}\n{line}")
    with pytest.raises(SpringFileError) as ei:
        loads_spring(text, source="x.toml")
    assert "unknown" in str(ei.value) and known in str(ei.value), ei.value


def test_profile_and_supports_keys_are_checked_too():
    text = default_spring_path().with_name("wagon-spring-nip-shackle.toml").read_text()
    assert "[supports]" in text
    with pytest.raises(SpringFileError, match=r"supports\.shackle_lenth: unknown key; did you mean 'shackle_length'"):
        loads_spring(text.replace("[supports]", "[supports]\nshackle_lenth = 0.1"), source="x.toml")
    asym = default_spring_path().with_name("asymmetric-spring.toml").read_text()
    assert "[leaf.profile]" in asym
    with pytest.raises(SpringFileError, match=r"profile\.thicknes: unknown key; did you mean 'thickness'"):
        loads_spring(asym.replace("[leaf.profile]", "[leaf.profile]\nthicknes = [0.01, 0.01]", 1), source="x.toml")


def test_every_shipped_spring_loads_without_unknown_keys():
    springs = [f for f in sorted(default_spring_path().parent.glob("*.toml")) if not f.name.endswith("-element.toml")]
    assert len(springs) >= 4  # reference, asymmetric, nip-and-shackle, rebound-polymer
    for f in springs:  # (*-element.toml are the ride's hysteretic elements, not spring files)
        s = load_spring(f)  # strict: an unknown key would raise
        assert loads_spring(s.to_toml()) == s, f


def test_missing_file(tmp_path):
    with pytest.raises(SpringFileError, match="not found"):
        load_spring(tmp_path / "nope.toml")


def test_damping_table_defaults_validates_and_roundtrips():
    from leafspring.fem.spring import DEFAULT_DAMPING_FREQUENCY, DEFAULT_DAMPING_RATIO

    # a file without [damping] (every older spring file) gets the documented default
    old = GOOD.split("[damping]")[0] + "[test]" + GOOD.split("[test]")[1]
    s = loads_spring(old)
    assert (s.damping_ratio, s.damping_frequency) == (DEFAULT_DAMPING_RATIO, DEFAULT_DAMPING_FREQUENCY)
    from dataclasses import replace

    from leafspring.fem.spring import DEFAULT_DAMPING_UPPER_FREQUENCY

    assert s.damping_upper_frequency == DEFAULT_DAMPING_UPPER_FREQUENCY
    mass_only = replace(s, damping_upper_frequency=0.0)  # upper_frequency = 0: the mass-proportional term alone
    assert mass_only.damping_alpha == pytest.approx(2 * DEFAULT_DAMPING_RATIO * 2 * np.pi * DEFAULT_DAMPING_FREQUENCY)
    assert mass_only.damping_coefficients[1:] == (0.0, 0.0)
    d = s.with_damping(0.013, 47.5)
    d2 = loads_spring(d.to_toml())
    assert d2 == d and (d2.damping_ratio, d2.damping_frequency) == (0.013, 47.5)
    assert d.content_hash() != s.content_hash()
    t = d.to_toml()
    _bad(t.replace("ratio = 0.013", "ratio = -0.01"), "damping.ratio", "-0.01", ">= 0.0")
    _bad(t.replace("ratio = 0.013", "ratio = 0.3"), "damping.ratio", "0.3", "< 0.2")
    _bad(t.replace("ratio = 0.013", 'ratio = "low"'), "damping.ratio", "a number is required")
    _bad(t.replace("frequency = 47.5", "frequency = 0.0"), "damping.frequency", "> 0")
    _bad("damping = 3\n" + old, "[damping]", "must be a table")
    _bad(t.replace("[damping]", "[damping]\nmodel = 1"), "damping.model", "unknown key")


# --- the issue-16 keys (profile tables, halves, supports): bad values are named with file, key and fix
ASYM = default_spring_path().with_name("asymmetric-spring.toml").read_text()
NIP = default_spring_path().with_name("wagon-spring-nip-shackle.toml").read_text()


def test_profile_not_strictly_increasing():
    msg = _bad(ASYM.replace("s         = [-0.460, -0.300, -0.150", "s         = [-0.460, -0.300, -0.300"),
               "leaf[3].profile.s", "strictly increasing", "entry 3", "front tip")
    assert "-0.3" in msg


def test_profile_negative_thickness():
    _bad(ASYM.replace("thickness = [ 0.010,  0.0157", "thickness = [ -0.010,  0.0157"),
         "leaf[3].profile.thickness", "entry 1", "-0.01", "> 0")


def test_profile_with_length_keys():
    _bad(ASYM.replace('kind = "graduated"\nliner_length = 0.040', 'kind = "graduated"\nlength = 1.0\nliner_length = 0.040'),
         "leaf[3].length", "[leaf.profile]", "remove length")


def test_profile_must_pass_the_clamp():
    _bad(ASYM.replace("s         = [-0.460", "s         = [-0.040").replace("-0.300, -0.150, -0.060, 0.060",
                                                                           "-0.030, -0.020, -0.010, 0.060"),
         "leaf[3].profile.s", "clamp edges")


def test_shackle_without_length():
    _bad(NIP.replace("shackle_length = 0.100", ""), "supports.shackle_length", "missing",
         'supports.rear = "shackle"', "add shackle_length")


def test_unknown_support_type():
    _bad(NIP.replace('front = "pin"', 'front = "hinge"'), "supports.front", "'hinge'", "roller, pin, shackle")


def test_length_mixed_with_front_length():
    _bad(ASYM.replace("front_length = 0.560", "length = 1.2\nfront_length = 0.560"), "leaf[1].length",
         "front_length", "not both", "remove length")


def test_front_without_rear_length():
    _bad(ASYM.replace("rear_length = 0.640", ""), "leaf[1].rear_length", "missing")


def test_unknown_leaf_kind_and_order():
    _bad(NIP.replace('kind = "graduated"', 'kind = "spare"', 1), "leaf[2].kind", "'spare'", "rebound")
    _bad(NIP.replace('kind = "main"', 'kind = "graduated"'), "leaf[1].kind", "main leaf")


def test_eye_only_on_the_main_leaf():
    _bad(NIP.replace("free_camber = 0.0290", "free_camber = 0.0290\neye_diameter = 0.03"), "leaf[2].eye_diameter",
         "only the main leaf")


def test_liner_keys_need_a_liner():
    _bad(NIP.replace("eye_diameter = 0.040", "eye_diameter = 0.040\nliner_modulus = 3e9"),
         "leaf[1].liner_modulus", "without a liner")


def test_free_camber_too_large():
    _bad(NIP.replace("free_camber = 0.0290", "free_camber = 0.5"), "leaf[2].free_camber", "too large")


def test_issue16_keys_roundtrip_and_hash():
    for text in (ASYM, NIP):
        s = loads_spring(text)
        assert loads_spring(s.to_toml()) == s
        assert s.content_hash() != load_spring().content_hash()
