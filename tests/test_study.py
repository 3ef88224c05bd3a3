"""Study files: good ones parse to SI, bad ones give one line naming file, key and rule."""
import math
from pathlib import Path

import pytest

from xphd.cli import main
from xphd.study import STANDARD_GRAVITY, StudyError, load_study, parse_study

STUDIES = sorted(Path(__file__).resolve().parent.parent.joinpath("studies").glob("*.toml"))

GOOD = """
name = "t"
[impactor]
mass = "264 g"
radius = "20 mm"
drop_height = "1 m"
[fluid]
viscosity = "1 mPa*s"
[layer]
kozeny_k = 7.5
[backing]
alpha_bar = 0.5
[design]
sigma0 = [0.05, 0.35]
thickness = ["1 mm", "6 mm"]
fibre_diameter = ["2 um", 6e-5]
[search]
trials = 10
sampler = "random"
seed = 1
[constraints]
min_final_porosity = 0.05
max_peak_pressure = "10 MPa"
"""


@pytest.mark.parametrize("path", STUDIES, ids=lambda p: p.stem)
def test_shipped_studies_parse(path):
    study = load_study(path)
    assert study.name and study.content_hash
    assert study.free_variables()


def test_units_become_si():
    st = parse_study(GOOD, "good.toml")
    assert st.scenario["mass"] == pytest.approx(0.264, rel=1e-15)
    assert st.scenario["radius"] == pytest.approx(0.02, rel=1e-15)
    assert st.scenario["velocity"] == pytest.approx(math.sqrt(2 * STANDARD_GRAVITY), rel=1e-15)
    assert st.scenario["viscosity"] == pytest.approx(1e-3, rel=1e-15)
    assert st.box["thickness"] == pytest.approx((1e-3, 6e-3), rel=1e-15)
    assert st.box["fibre_diameter"] == pytest.approx((2e-6, 6e-5), rel=1e-15)
    assert st.constraints["max_peak_pressure"] == pytest.approx(1e7)
    assert st.search == {"trials": 10, "sampler": "random", "seed": 1, "batch": 16,
                         "polish": True}


def test_hash_ignores_comments_and_budget_but_not_physics():
    base = parse_study(GOOD, "a.toml").content_hash
    assert parse_study("# hi\n" + GOOD.replace("trials = 10", "trials = 99"), "b.toml") \
        .content_hash == base
    assert parse_study(GOOD.replace('"264 g"', '"0.264 kg"'), "c.toml").content_hash == base
    assert parse_study(GOOD.replace('"264 g"', '"265 g"'), "d.toml").content_hash != base


BAD = [
    ('mass = "264 g"', 'mass = "264 m"', "impactor.mass", "expected a quantity in kg"),
    ('mass = "264 g"', 'mass = "heavy"', "impactor.mass", "cannot read"),
    ('mass = "264 g"', "mass = -1", "impactor.mass", "must be > 0"),
    ('mass = "264 g"', "", "impactor.mass", "is required"),
    ('mass = "264 g"', 'mass = "264 g"\ncolour = "red"', "impactor.colour", "unknown key"),
    ('drop_height = "1 m"', 'drop_height = "1 m"\nvelocity = 3', "impactor.velocity",
     "exactly one"),
    ("sigma0 = [0.05, 0.35]", "sigma0 = [0.35, 0.05]", "design.sigma0", "inverted"),
    ("sigma0 = [0.05, 0.35]", "sigma0 = [0.05, 0.05]", "design.sigma0", "empty or inverted"),
    ("sigma0 = [0.05, 0.35]", "sigma0 = [0.001, 0.35]", "design.sigma0", "verified domain"),
    ("sigma0 = [0.05, 0.35]", "sigma0 = [0.05, 0.35, 0.5]", "design.sigma0", "[low, high]"),
    ('thickness = ["1 mm", "6 mm"]', 'thickness = ["1 mm", "6 kg"]', "design.thickness[1]",
     "in m"),
    ("alpha_bar = 0.5", "alpha_bar = -1", "backing.alpha_bar", "verified domain"),
    ("alpha_bar = 0.5", 'alpha_bar = "0.5 m"', "backing.alpha_bar", "dimensionless"),
    ("trials = 10", "trials = 0", "search.trials", ">= 1"),
    ("trials = 10", 'trials = "ten"', "search.trials", "integer"),
    ('sampler = "random"', 'sampler = "magic"', "search.sampler", "must be one of"),
    ("min_final_porosity = 0.05", "min_final_porosity = 2", "constraints.min_final_porosity",
     "porosity range"),
    ("[constraints]", "[constrains]", "constrains", "unknown section"),
    ("kozeny_k = 7.5", "kozeny_k = true", "layer.kozeny_k", "expected a number"),
]


@pytest.mark.parametrize("old, new, key, rule", BAD, ids=[b[2] + ":" + b[3] for b in BAD])
def test_bad_study_names_file_key_and_rule(old, new, key, rule):
    text = GOOD.replace(old, new, 1)
    assert text != GOOD
    with pytest.raises(StudyError) as err:
        parse_study(text, "bad.toml")
    msg = str(err.value)
    assert msg.startswith(f"bad.toml: {key}: ") and rule in msg and "\n" not in msg


def test_not_toml_and_missing_file(tmp_path):
    with pytest.raises(StudyError, match=r"^x.toml: not valid TOML"):
        parse_study("this is = = not toml", "x.toml")
    with pytest.raises(StudyError, match="no such study file"):
        load_study(tmp_path / "missing.toml")


def test_lists_only_where_they_make_sweep_dimensions():
    st = parse_study(GOOD.replace('mass = "264 g"', 'mass = ["264 g", "1 kg"]'), "l.toml")
    assert st.scenario["mass"] == pytest.approx((0.264, 1.0))
    with pytest.raises(StudyError, match=r"impactor.mass: a list makes a sweep dimension"):
        st.scenario_value("mass")
    # a sphere's radii make a sweep dimension too (two headform sizes); other commands
    # need one value
    st = parse_study(GOOD.replace('radius = "20 mm"', 'radius = ["20 mm", "30 mm"]'), "r.toml")
    with pytest.raises(StudyError, match=r"impactor.radius: a list makes a sweep dimension"):
        st.scenario_kwargs()
    with pytest.raises(StudyError, match=r"fluid.density: must be a single value"):
        parse_study(GOOD.replace("[fluid]", '[fluid]\ndensity = ["1000 kg/m^3", "1100 kg/m^3"]'),
                    "d.toml")


def test_cli_bad_study_one_line_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(GOOD.replace("sigma0 = [0.05, 0.35]", "sigma0 = [0.35, 0.05]"))
    assert main(["run", str(bad), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bad.toml: design.sigma0:" in err[0] and "Traceback" not in err[0]
    assert not (tmp_path / "out").exists()  # stopped before any work


def test_cli_version_and_help(capsys):
    assert main(["--version"]) == 0
    assert "xphd" in capsys.readouterr().out
    assert main(["--help"]) == 0
    assert "run" in capsys.readouterr().out


def test_content_hash_follows_a_replaced_study():
    """The hash is computed from the fields: dataclasses.replace cannot leave it stale."""
    import dataclasses

    study = parse_study(GOOD, "a.toml")
    box = dict(study.box, thickness=(study.box["thickness"][0], 2 * study.box["thickness"][1]))
    assert dataclasses.replace(study, box=box).content_hash != study.content_hash
    assert dataclasses.replace(study, name="other").content_hash == study.content_hash
