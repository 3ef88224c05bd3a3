"""xphd fit: recovers alpha_bar and k from synthetic drop tests; refuses ill-posed fits."""
import json
from pathlib import Path

import pytest

import xphd
from xphd.cli import main
from xphd.fit import FitError, fit_backing
from xphd.study import load_study

DROP = Path(__file__).resolve().parent.parent / "studies" / "drop-test.toml"
LAYER = {"sigma0": 0.1, "thickness": 5e-3, "fibre_diameter": 4e-6}


def synthetic(study, alpha, k):
    kw = dict(study.scenario_kwargs(), alpha_bar=alpha, kozeny_k=k)
    r = xphd.evaluate_design(**LAYER, **kw)
    return {"final_thickness": float(r.final_thickness), "peak_force": float(r.peak_force)}


@pytest.mark.parametrize("alpha", [0.0, 0.3, 1.7, 6.0])
def test_recovers_alpha_from_the_footprint(alpha):
    study = load_study(DROP)
    meas = synthetic(study, alpha, study.scenario["kozeny_k"])
    res = fit_backing(study, LAYER, {"final_thickness": meas["final_thickness"]})
    assert res["values"]["alpha_bar"] == pytest.approx(alpha, abs=1e-8)
    assert abs(res["residuals"]["final_thickness"]) < 1e-12


@pytest.mark.parametrize("alpha, k", [(1.7, 6.0), (0.4, 9.0)])
def test_recovers_alpha_and_k_from_two_measurements(alpha, k):
    study = load_study(DROP)
    res = fit_backing(study, LAYER, synthetic(study, alpha, k), fit=("alpha_bar", "kozeny_k"))
    assert res["values"]["alpha_bar"] == pytest.approx(alpha, rel=1e-6, abs=1e-8)
    assert res["values"]["kozeny_k"] == pytest.approx(k, rel=1e-6)


def test_unreachable_measurement_sits_on_a_bound():
    study = load_study(DROP)
    meas = synthetic(study, 0.0, 7.5)
    res = fit_backing(study, LAYER, {"final_thickness": 0.9 * meas["final_thickness"]})
    assert res["values"]["alpha_bar"] == 0.0 and res["at_bound"] == ["alpha_bar"]


@pytest.mark.parametrize("measured, fit, rule", [
    ({}, ("alpha_bar",), "no measurement"),
    ({"final_thickness": 1e-3}, ("alpha_bar", "kozeny_k"), "need as many measurements"),
    ({"final_thickness": 1e-4}, ("alpha_bar",), "between sigma0 h0"),
    ({"final_thickness": 1e-3}, ("sigma0",), "cannot be fitted"),
])
def test_ill_posed_fits(measured, fit, rule):
    with pytest.raises(FitError, match=rule):
        fit_backing(load_study(DROP), LAYER, measured, fit=fit)


def test_cli(tmp_path, capsys):
    study = load_study(DROP)
    meas = synthetic(study, 1.2, 7.5)
    argv = ["fit", str(DROP), "--design", "sigma0=0.1", "--design", "thickness=5 mm",
            "--design", "fibre_diameter=4 um", "--final-thickness",
            f"{meas['final_thickness'] * 1e3!r} mm", "--out", str(tmp_path)]
    assert main(argv) == 0
    data = json.loads((tmp_path / "fit.json").read_text())
    assert data["values"]["alpha_bar"] == pytest.approx(1.2, abs=1e-7)
    assert (tmp_path / "fit_profile.png").read_bytes()[:4] == b"\x89PNG"
    capsys.readouterr()
    assert main(["fit", str(DROP), "--design", "sigma0=0.1", "--final-thickness", "1 mm"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--design thickness=VALUE is required" in err[0]
