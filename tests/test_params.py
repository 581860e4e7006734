"""Parameters: Table 1 / Table 3 defaults, TOML overrides, and rejection of bad values with a clear message."""

from __future__ import annotations

import dataclasses
import math

import pytest

from unicycle_xval.core.params import DEFAULT, ParameterError, Params, from_mapping, load_params


def test_defaults_are_table_1_and_table_3():
    assert DEFAULT.plant.as_dict() == {"rw": 0.203, "rf": 0.3, "mw": 7.0, "mf": 15.0, "If": 0.45, "Iw": 0.1445,
                                       "mu_phi": 3.5, "mu_theta": 0.12, "k_tau": 1.64, "g": 9.81,
                                       "mu_tyre": 1.0,  # not in Table 1: twice the traction fig8 needs
                                       # the paper's open questions, off: an ideal hub
                                       "hub_coulomb_Nm": 0.0, "hub_static_Nm": None, "cogging_Nm": 0.0,
                                       "cogging_periods": 56.0}
    assert DEFAULT.controller.as_dict() == {"Kp": 800.0, "Td": 0.1, "Tf": 0.01, "u_max": 100.0,
                                            "tau_full_scale": 30.0, "rate_hz": 1000.0}
    assert DEFAULT.controller.dt == 1e-3
    assert DEFAULT.sensor.as_dict() == {"rate_hz": None, "delay_s": 0.0, "noise_phi_rad": 0.0,
                                        "quantization_rad": 0.0, "seed": 0}
    assert DEFAULT.sensor.ideal and not DEFAULT.plant.hub_friction


def test_params_are_frozen_and_documented():
    with pytest.raises(dataclasses.FrozenInstanceError):
        DEFAULT.plant.mf = 1.0  # type: ignore[misc]
    for section in (DEFAULT.plant, DEFAULT.controller, DEFAULT.sensor):
        assert all("[" in doc for doc in section.docs().values())  # every doc names its unit


def test_toml_overrides_a_subset(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text("[plant]\nmf = 85.0\n[controller]\nKp = 1200\n")
    p = load_params(f)
    assert p.plant.mf == 85.0 and p.controller.Kp == 1200.0 and isinstance(p.controller.Kp, float)
    assert p.plant.rw == DEFAULT.plant.rw and p.controller.Td == DEFAULT.controller.Td
    assert load_params(None) == DEFAULT


@pytest.mark.parametrize(
    "text, message",
    [
        ("[plant]\nmass = 3.0\n", "plant.mass: unknown key"),
        ("[wheel]\nrw = 0.2\n", "wheel: unknown section"),
        ("[plant]\nmf = \"heavy\"\n", "plant.mf: must be a number, got str"),
        ("[plant]\nmf = true\n", "plant.mf: must be a number, got bool"),
        ("[plant]\nmf = nan\n", "plant.mf: must be finite"),
        ("[plant]\nrf = inf\n", "plant.rf: must be finite"),
        ("[plant]\nmf = 0.0\n", "plant.mf: must be > 0"),
        ("[plant]\nmw = -7.0\n", "plant.mw: must be > 0"),
        ("[plant]\nrw = 0\n", "plant.rw: must be > 0"),
        ("[plant]\nIf = -0.1\n", "plant.If: must be > 0"),
        ("[plant]\nmu_phi = -1\n", "plant.mu_phi: must be >= 0"),
        ("[plant]\nmu_theta = -0.1\n", "plant.mu_theta: must be >= 0"),
        ("[plant]\nIw = 5.0\n", "plant.Iw: 5.0 kg m^2 exceeds mw*rw^2"),
        ("[controller]\nrate_hz = 0\n", "controller.rate_hz: must be > 0"),
        ("[controller]\nu_max = -100\n", "controller.u_max: must be > 0"),
        ("[controller]\nTd = -0.1\n", "controller.Td: must be >= 0"),
        ("plant = 3\n", "plant: must be a table"),
        ("[plant\nmf = 1\n", "malformed TOML"),
    ],
)
def test_bad_files_are_rejected_naming_the_key(tmp_path, text, message):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(ParameterError) as err:
        load_params(f)
    assert message in str(err.value) and str(f) in str(err.value)
    assert "\n" not in str(err.value)


def test_missing_file_is_named(tmp_path):
    with pytest.raises(ParameterError, match="not found"):
        load_params(tmp_path / "nope.toml")


def test_replace_validates():
    assert Params().replace(plant={"mf": 16.5}).plant.mf == 16.5
    with pytest.raises(ParameterError, match="plant.mf"):
        from_mapping({"plant": {"mf": -math.inf}})
