"""Scenarios: the same loading, overrides, resolved document and error
messages as the command line."""

import pytest

import adkit


def test_paper_is_the_embedded_default_and_its_document_is_scenario_show(cli):
    s = adkit.Scenario.paper()
    assert s.origin == "<embedded default scenario>"
    assert s.is_paper_study()
    assert s.trackers == ["ST1", "ST2"]
    assert s.to_toml() == cli.run("scenario", "show").stdout


def test_with_builds_the_set_strings_of_the_command_line(cli):
    s = adkit.Scenario.paper().with_(
        **{
            "orbit.altitude_km": 700,
            "trackers.ST1.boresight_body": [0.5, -0.75, -0.45],
            "filter.measurement": "per-tracker",
            "keepout.step_s": 2.5,
        }
    )
    assert s.overrides == (
        "orbit.altitude_km=700",
        "trackers.ST1.boresight_body=[0.5, -0.75, -0.45]",
        "filter.measurement=per-tracker",
        "keepout.step_s=2.5",
    )
    shown = cli.run("scenario", "show", *[a for o in s.overrides for a in ("--set", o)]).stdout
    assert s.to_toml() == shown
    assert not s.is_paper_study()
    # Overrides accumulate, in order; a dict argument works like kwargs.
    t = s.with_({"orbit.altitude_km": 710})
    assert t.overrides[-1] == "orbit.altitude_km=710"
    assert "altitude_km = 710" in t.to_toml()


def test_python_values_become_toml():
    s = adkit.Scenario.paper()
    assert s.with_(name="true").name == "true"  # a str stays a str
    assert s.with_(name=" padded ").name == " padded "
    assert s.with_(name="700").name == "700"
    assert s.with_(**{"mission.start": "2026-01-01T00:00:00", "mission.duration_days": 0.5}).overrides == (
        "mission.start=2026-01-01T00:00:00",
        "mission.duration_days=0.5",
    )
    assert s.with_(**{"filter.innovation_gate_sigma": float("inf")}).overrides == ("filter.innovation_gate_sigma=inf",)
    assert s.with_(**{"requirements.attitude_knowledge_arcsec_3sigma": (12, 12, 13)}).overrides == (
        "requirements.attitude_knowledge_arcsec_3sigma=[12, 12, 13]",
    )
    with pytest.raises(TypeError, match="cannot write a object"):
        s.with_(name=object())


def test_to_toml_loads_back_to_the_same_scenario():
    s = adkit.Scenario.paper().with_(**{"orbit.altitude_km": 700})
    again = adkit.Scenario.from_toml(s.to_toml())
    assert again.to_toml() == s.to_toml()


def test_load_a_file(repo, cli):
    path = repo / "examples" / "low-grade" / "scenario.toml"
    s = adkit.Scenario.load(path)
    assert s.origin == str(path)
    assert s.to_toml() == cli.run("scenario", "show", "--scenario", path).stdout
    with pytest.raises(OSError, match="cannot read scenario file"):
        adkit.Scenario.load(repo / "no-such-file.toml")


@pytest.mark.parametrize(
    "key, value, key_path, shown",
    [
        ("orbit.altitude_km", 10, "orbit.altitude_km", "10"),
        ("orbit.altitud_km", 700, "orbit.altitud_km", "700"),
        ("filter.measurement", "bogus", "filter.measurement", "bogus"),
        ("trackers.ST9.sun_keepout_deg", 35, "trackers.ST9.sun_keepout_deg", "35"),
    ],
)
def test_errors_carry_the_command_lines_message(cli, key, value, key_path, shown):
    with pytest.raises(adkit.ScenarioError) as info:
        adkit.Scenario.paper().with_(**{key: value})
    e = info.value
    assert isinstance(e, ValueError)
    assert str(e) == cli.error("scenario", "show", "--set", f"{key}={shown}")
    assert (e.key_path, e.value) == (key_path, shown)


def test_errors_in_a_file_name_the_file_and_key(tmp_path, cli):
    bad = adkit.Scenario.paper().to_toml().replace("altitude_km = 685.0", "altitude_km = 12.0")
    f = tmp_path / "bad.toml"
    f.write_text(bad)
    with pytest.raises(adkit.ScenarioError) as info:
        adkit.Scenario.load(f)
    assert str(info.value) == cli.error("scenario", "check", f)
    assert info.value.key_path == "orbit.altitude_km"
    assert info.value.value == "12"
    with pytest.raises(adkit.ScenarioError, match=r"^mine\.toml:1:\d+: TOML syntax error") as info:
        adkit.Scenario.from_toml("name = \n", origin="mine.toml")
    assert info.value.key_path is None and info.value.value is None


def test_float_overrides_are_written_as_a_person_would(cli):
    # 1e308 reaches the override as `1e+308`, not as 309 digits, so the
    # message is the one `--set orbit.altitude_km=1e+308` gives.
    with pytest.raises(adkit.ScenarioError) as info:
        adkit.Scenario.paper().with_(**{"orbit.altitude_km": 1e308})
    assert str(info.value) == cli.error("scenario", "show", "--set", "orbit.altitude_km=1e+308")
    assert len(str(info.value)) < 200 and info.value.value == "1e+308"
    assert adkit.Scenario.paper().with_(**{"orbit.altitude_km": 700.5}).to_toml().count("700.5") >= 1
