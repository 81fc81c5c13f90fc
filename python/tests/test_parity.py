"""The module's numbers are the command's: `analyze` and `run` against `pfclab analyze --json`
and `pfclab run --json` / `--csv` for every bundled scenario, to the last digit."""

import csv
import io

import numpy as np
import pytest

import pfclab

BUNDLED = sorted(pfclab.scenarios())


def _strip_timing(v):
    if isinstance(v, dict):
        return {k: _strip_timing(x) for k, x in v.items() if not (k == "timing_ms" or k.startswith("wall_ms"))}
    if isinstance(v, list):
        return [_strip_timing(x) for x in v]
    return v


def _pairs(z):
    return [[float(x.real), float(x.imag)] for x in z]


@pytest.mark.parametrize("name", BUNDLED)
def test_analyze_equals_the_command(cli, name):
    want = cli.json("analyze", name, "--json", "--no-timing")
    a = pfclab.analyze(name)
    assert _strip_timing(a.to_dict()) == want
    # the typed fields carry the same numbers, bit for bit
    assert _pairs(a.poles) == want["poles"]
    assert _pairs(a.zeros) == want["zeros"]
    assert a.n == want["n"] and a.kfr == want["kfr"]
    assert a.zero_crossing_kfr == want["zero_crossing_kfr"]
    assert a.real_pole_crossing_kfr == want["real_pole_crossing_kfr"]
    th = want["thresholds"]
    assert a.thresholds.k_star_full == th["k_star_full"]
    assert a.thresholds.k_star_reduced == th["k_star_reduced"]
    assert a.thresholds.pi_kp_intervals.tolist() == th["pi_kp_intervals"]
    assert a.thresholds.k_intervals_full.tolist() == th["k_intervals_full"]
    assert a.reduced.num.tolist() == want["reduced"]["num"]
    assert a.reduced.den.tolist() == want["reduced"]["den"]
    if "error" in want["pfc"]:
        assert a.pfc is None and a.design_error == want["pfc"]["error"]
    else:
        num, den = a.F
        assert num.tolist() == want["pfc"]["num"] and den.tolist() == want["pfc"]["den"]
        assert a.augmented.aspr_full == want["augmented"]["aspr_full"]
        assert _pairs(a.augmented.zeros_full) == want["augmented"]["zeros_full"]
    assert a.bode.omega.tolist() == want["bode"]["omega"]
    assert a.bode.full_mag_db.tolist() == want["bode"]["full_mag_db"]


def test_analyze_overrides_equal_the_command(cli):
    for args, kw in [
        (["--n", "60"], {"n": 60}),
        (["--kfr", "-40"], {"kfr": -40.0}),
        (["--speed", "1.0"], {"speed": 1.0}),
    ]:
        want = cli.json("analyze", "paper", *args, "--json", "--no-timing")
        got = _strip_timing(pfclab.analyze("paper", **kw).to_dict())
        assert got == want, args


def _csv_columns(text):
    rows = list(csv.DictReader(io.StringIO(text)))
    return {k: [r[k] for r in rows] for k in rows[0]} if rows else {}


@pytest.mark.parametrize("name", BUNDLED)
def test_run_equals_the_command(cli, tmp_path, name):
    out = tmp_path / "signals.csv"
    want = cli.json("run", name, "--json", "--no-timing", "--csv", str(out))
    r = pfclab.run(name)
    assert _strip_timing(r.to_dict()) == want
    cols = _csv_columns(out.read_text())
    names = [c["name"] for c in want["cases"]]
    assert [c.name for c in r] == names
    for case, w in zip(r, want["cases"]):
        assert case.verdict.word == w["verdict"] and case.verdict.stable == w["stable"]
        assert case.verdict.text == w["verdict_text"]
        assert case.k_final == w["k_final"] and case.t_adapted == w["t_adapted"]
        assert case.metrics["omega0"].overshoot_pct == w["metrics"]["omega0"]["overshoot_pct"]
        assert case.metrics["omegaL"].t_settle == w["metrics"]["omegaL"]["t_settle"]
        # the sampled signals: the CSV's columns (keys omega0, omegaL, ...) for this case
        rows = [i for i, c in enumerate(cols["case"]) if c == case.name.replace(",", ";")]
        assert len(rows) == case.t.size
        for key, attr in [("t", "t"), ("omega0", "omega_0"), ("omegaL", "omega_L"), ("u", "u"), ("k", "k"), ("e", "e")]:
            got = getattr(case, attr)
            assert got.tolist() == [float(cols[key][i]) for i in rows], (case.name, key)
        assert case.field.shape == (case.field_t.size, case.field_z.size)
        assert case.field_z[0] == 0.0 and case.field_z[-1] == pytest.approx(pfclab.Scenario.load(name).plant.L)
        assert np.isfinite(case.field).all()


def test_run_overrides_equal_the_command(cli):
    want = cli.json("run", "paper", "--t-end", "8", "--rtol", "1e-5", "--atol", "1e-6", "--n", "40", "--json", "--no-timing")
    got = pfclab.run("paper", t_end=8.0, rtol=1e-5, atol=1e-6, n=40)
    assert _strip_timing(got.to_dict()) == want
    assert got[0].t[-1] == pytest.approx(8.0)


def test_field_motor_end_is_the_motor_speed():
    """phi_dot(0, t) is the motor speed and phi_dot(L, t) the load speed, at the frames' times."""
    c = pfclab.run("scenario1-tracking", t_end=10.0)[0]
    for j in range(0, c.field_t.size, max(1, c.field_t.size // 7)):
        i = int(np.argmin(np.abs(c.t - c.field_t[j])))
        if abs(c.t[i] - c.field_t[j]) < 1e-12:
            assert c.field[j, 0] == pytest.approx(c.omega_0[i], rel=1e-9, abs=1e-12)
            assert c.field[j, -1] == pytest.approx(c.omega_L[i], rel=1e-9, abs=1e-12)


def test_atlas_equals_the_command(cli, tmp_path):
    out = tmp_path / "atlas.csv"
    cli.run("atlas", "paper", "--grid", "J2=0.9:1.1:2", "--grid", "tau_st=0.8:1.2:2", "--t-end", "15", "--rtol", "1e-3",
            "--atol", "1e-4", "--csv", str(out), "--jobs", "1")
    s = pfclab.Scenario.load("paper")
    s.update({"sim": {"t_end": 15.0, "rtol": 1e-3, "atol": 1e-4}})
    a = pfclab.atlas(s, grid={"J2": (0.9, 1.1, 2), "tau_st": (0.8, 1.2, 2)}, jobs=2)
    want = _csv_columns(out.read_text())
    assert list(a.columns) == list(want)
    assert a.rows == 4 and dict(a).keys() == a.columns.keys()
    for k, col in a.columns.items():
        w = want[k]
        if col.dtype == float:
            assert [float(x) if x != "" else None for x in w] == [None if np.isnan(x) else x for x in col.tolist()], k
        elif col.dtype == bool:
            assert [x == "true" for x in w] == col.tolist(), k
        elif col.dtype == np.int64:
            assert [int(x) for x in w] == col.tolist(), k
        else:
            assert w == [str(x) for x in col.tolist()], k
    assert set(a["verdict"].tolist()) <= set(pfclab.VERDICTS) | {"not-simulated"}
    df = a.to_pandas()
    assert df.shape == (4, len(want))


def test_atlas_sampled_design_is_reproducible():
    s = pfclab.Scenario.load("paper")
    s.update({"sim": {"t_end": 5.0, "rtol": 1e-3, "atol": 1e-4}})
    a = pfclab.atlas(s, sample="sobol:3", params={"J2": (0.5, 1.5)}, seed=7, jobs=1)
    b = pfclab.atlas(s, sample="sobol:3", params={"J2": (0.5, 1.5)}, seed=7, jobs=2)
    assert a.jsonl == b.jsonl
    assert a["J2_factor"].min() >= 0.5 and a["J2_factor"].max() <= 1.5
