"""Scenarios: attribute access, validation with the command's messages, TOML round trips."""

import copy
import pickle

import pytest

import pfclab


def test_bundled_names_and_descriptions(cli):
    names = pfclab.scenarios()
    listed = cli.run("scenarios").stdout
    for name, description in names.items():
        assert name in listed and description in listed
    assert "paper" in names and names["paper"].startswith("Nominal design")


def test_attributes_read_the_file_keys():
    s = pfclab.Scenario.load("paper")
    assert s.name == "paper"
    assert s.plant.J2 == 1500.0 and s.plant.n == 100
    assert s.friction.tau_st == 515.0
    assert s.controller.type == "pfc"
    assert s.controller.lambda_ == s.controller["lambda"] == 0.1
    assert s.design.ld_factors[0] == [1.0, 0.8]
    assert "J2" in dir(s.plant) and "plant" in dir(s)
    assert s.reference.measure_from is None  # optional, unset
    with pytest.raises(AttributeError, match="J3"):
        s.plant.J3


def test_set_is_validated_and_a_refused_value_changes_nothing():
    s = pfclab.Scenario.load("paper")
    s.plant.J2 = 1800.0
    assert s.plant.J2 == 1800.0
    s.plant.n = 60  # an int key takes an int
    assert s.plant.n == 60
    for key, value, message in [
        ("J2", -1.0, "plant.J2 = -1: must be a finite number > 0"),
        ("J2", float("nan"), "plant.J2 = NaN: must be a finite number > 0"),
        ("J2", "heavy", "plant.J2: invalid type: string \"heavy\", expected f64"),
        ("n", 60.5, "plant.n: invalid type: floating point `60.5`, expected usize"),
        ("n", 1, "plant.n = 1: needs at least 2 grid intervals"),
    ]:
        with pytest.raises(ValueError) as e:
            setattr(s.plant, key, value)
        assert str(e.value) == message
    with pytest.raises(ValueError, match="unknown field `J3`"):
        s.plant.J3 = 1.0
    assert s.plant.J2 == 1800.0 and s.plant.n == 60


@pytest.mark.parametrize(
    "table,key,value",
    [
        ("plant", "J2", "-1.0"),
        ("plant", "n", "1"),
        ("friction", "b_sb", "0.0"),
        ("sim", "rtol", "-1e-6"),
        ("controller", "gain_floor", "2000.0"),
        ("analysis", "k_range", "[10.0, 1.0]"),
    ],
)
def test_messages_are_the_commands(cli, tmp_path, table, key, value):
    """A value the command refuses in a file is refused here with the same message."""
    s = pfclab.Scenario.load("paper")
    text = s.to_toml().replace(f"\n[{table}]\n", f"\n[{table}]\n{key} = {value}\n", 1)
    # the key now appears twice in the table: keep the first (the bad value)
    lines, seen, inside = [], False, False
    for line in text.splitlines():
        if line.startswith("["):
            inside = line == f"[{table}]"
        if inside and line.split("=")[0].strip() == key:
            if seen:
                continue
            seen = True
        lines.append(line)
    f = tmp_path / "bad.toml"
    f.write_text("\n".join(lines) + "\n")
    want = cli.error("analyze", str(f))
    with pytest.raises(ValueError) as e:
        s[table][key] = eval(value)
    assert str(e.value) == want
    with pytest.raises(ValueError) as e:
        pfclab.Scenario.from_toml(f.read_text(), str(f))
    assert str(e.value) == want


def test_update_changes_dependent_keys_together():
    s = pfclab.Scenario.load("paper")
    with pytest.raises(ValueError, match="k_range"):
        s.analysis.k_range = [1e9, 1e10] if False else [10.0, 1.0]
    s.update({"analysis": {"k_range": [10.0, 1e7]}, "plant": {"J2": 1600.0}})
    assert s.analysis.k_range == [10.0, 1e7] and s.plant.J2 == 1600.0


def test_toml_round_trip_of_a_modified_scenario(cli, tmp_path):
    s = pfclab.Scenario.load("scenario3-robustness")
    s.plant.J2 = 1750.0
    s.friction.tau_st = 600.0
    s.controller.gain_floor = 1.2
    cases = s.case
    cases[0]["J2"] = 1.25
    s.case = cases
    text = s.to_toml()
    back = pfclab.Scenario.from_toml(text)
    assert back == s
    assert back.to_toml() == text
    assert back.case[0]["J2"] == 1.25
    # the command reads the file and gets the same scenario
    f = tmp_path / "modified.toml"
    f.write_text(text)
    assert pfclab.Scenario.load(f) == s
    want = cli.json("analyze", str(f), "--json", "--no-timing", "--n", "40")
    got = pfclab.analyze(s, n=40).to_dict()
    got.pop("timing_ms")
    assert got == want


def test_copies_are_independent():
    s = pfclab.Scenario.load("paper")
    for c in (s.copy(), copy.copy(s), copy.deepcopy(s), pickle.loads(pickle.dumps(s))):
        assert c == s
        c.plant.J2 = 1234.0
        assert s.plant.J2 == 1500.0


def test_bad_arguments_raise_value_errors():
    with pytest.raises(ValueError, match="not the name of a scenario"):
        pfclab.Scenario.load("no-such-scenario")
    with pytest.raises(ValueError, match="scenario bad.toml"):
        pfclab.Scenario.from_toml("[plant\nJ2 = 1", "bad.toml")
    with pytest.raises(ValueError, match="plant.n"):
        pfclab.analyze("paper", n=0)
    with pytest.raises(ValueError, match="plant.n"):
        pfclab.analyze("paper", n=10**6)
    with pytest.raises(ValueError, match="kfr or speed"):
        pfclab.analyze("paper", kfr=-75.0, speed=1.0)
    with pytest.raises(ValueError, match="sim.rtol"):
        pfclab.run("paper", rtol=-1.0)
    with pytest.raises(ValueError, match="sim.t_end"):
        pfclab.run("paper", t_end=float("inf"))
    with pytest.raises(ValueError, match="plant.n = -3: needs at least 2 grid intervals"):
        pfclab.run("paper", n=-3)
    with pytest.raises(ValueError, match="grid"):
        pfclab.atlas("paper")
    with pytest.raises(ValueError):
        pfclab.atlas("paper", grid={"no_such_parameter": (0.5, 1.5, 3)})
    with pytest.raises(ValueError):
        pfclab.atlas("paper", grid={"J2": (0.5, 1.5, 0)})
    with pytest.raises(ValueError):
        pfclab.atlas("paper", sample="sobol:4")
    with pytest.raises(ValueError):
        pfclab.atlas("paper", sample="grid:4", params={"J2": (0.5, 1.5)})
    with pytest.raises(TypeError):
        pfclab.analyze(42)
    with pytest.raises(TypeError):
        pfclab.record("not a result", "x.rrd")
