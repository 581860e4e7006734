"""A user's model file is the thing under test: ``--mjcf`` / ``--urdf`` files are simulated exactly as written.

The mutation table: one-line physical edits to copies of the checked-in models, each run through the public
command line. Each must be flagged (exit 1, the reference keeps Table 1), with the diagnosis naming the term
that changed, and the model card must show the edit; with ``--reference-from-model`` the same file agrees
wherever the analytic model can represent it. An edit is run on a scenario where it matters, and says why.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from unicycle_xval import model_file
from unicycle_xval.cli.compare import main
from unicycle_xval.cli.model_card import main as card_main

#: independent tests (each its own files and run): spread over the cores one by one (tests/conftest.py)
SPREAD = True

MJCF = model_file("unicycle.xml").read_text()
URDF = model_file("unicycle.urdf").read_text()
#: a 1 s run (every edit below shows within it: at least 9.6 x its bar, PyBullet's pitch damping, measured
#: 2026-12-20), in this process, without the video and the figures (what the report shows is tests/test_report.py's)
SHORT = ["--duration", "1", "--no-video", "--no-plots", "--jobs", "1"]

FRAME_INERTIAL_URDF = '<origin xyz="0 0 0.3" rpy="0 0 0"/>\n      <mass value="15.0"/>'
LAMP_MJCF = ('<geom name="frame_rod"', '<body name="lamp" pos="0 0 0.6"><inertial pos="0 0 0" mass="1" '
             'diaginertia="0.001 0.001 0.001"/></body>\n      <geom name="frame_rod"')
LAMP_URDF = ("</robot>", '  <joint name="lamp_mount" type="fixed">\n    <parent link="frame"/>\n    <child link="lamp"/>\n'
                         '    <origin xyz="0 0 0.6" rpy="0 0 0"/>\n  </joint>\n  <link name="lamp">\n    <inertial>\n'
                         '      <origin xyz="0 0 0" rpy="0 0 0"/>\n      <mass value="1"/>\n'
                         '      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/>\n'
                         '    </inertial>\n  </link>\n</robot>')

# id: (old, new, scenario, simulator, terms the diagnosis must name (at least these), cause, the card's
# difference key or a phrase of its not_representable list, representable by the analytic model)
#   Clamped scenarios (fig14) for what acts on the frame; free ones for the wheel (on the clamped rig the wheel
#   is held, so its mass cannot matter); fig8-closed-loop-motor for traction (the saturated motor asks 0.47).
MJCF_EDITS = {
    "wheel-mass": ('mass="7"', 'mass="7.35"', "small-angle-5deg", "mujoco", {"M[theta,theta]"}, "model", "mw", True),
    "frame-mass": ('mass="15"', 'mass="15.75"', "fig14-clamped-30deg", "mujoco", {"M[phi,phi]", "G[phi]"}, "model",
                   "mf", True),
    "frame-inertia": ('diaginertia="0.45 0.45 0.003"', 'diaginertia="0.4725 0.4725 0.003"', "fig14-clamped-30deg",
                      "mujoco", {"M[phi,phi]"}, "model", "If", True),
    "wheel-inertia": ('diaginertia="0.07225 0.1445 0.07225"', 'diaginertia="0.0758625 0.151725 0.0758625"',
                      "small-angle-5deg", "mujoco", {"M[theta,theta]"}, "model", "Iw", True),
    "com-z": ('pos="0 0 0.3" mass="15"', 'pos="0 0 0.315" mass="15"', "fig14-clamped-30deg", "mujoco",
              {"M[phi,phi]", "G[phi]"}, "model", "rf", True),
    "com-x": ('pos="0 0 0.3" mass="15"', 'pos="0.02 0 0.3" mass="15"', "fig14-clamped-30deg", "mujoco",
              {"G[phi]"}, "model", "off its axis", False),
    "pitch-damping": ('damping="3.5"', 'damping="3.675"', "fig14-clamped-30deg", "mujoco", {"D[phi]"}, "model",
                      "mu_phi", True),
    "wheel-damping": ('damping="0.12"', 'damping="0.126"', "fig8-closed-loop", "mujoco", {"D[theta]"}, "model",
                      "mu_theta", True),
    "hinge-damping": ('<joint name="wheel_hinge" type="hinge" axis="0 1 0" frictionloss="0"/>',
                      '<joint name="wheel_hinge" type="hinge" axis="0 1 0" frictionloss="0" damping="0.05"/>', "fig8-closed-loop",
                      "mujoco", {"D[theta]", "D[phi]"}, "model", "couples theta and phi", False),
    "armature": ('damping="3.5"', 'damping="3.5" armature="0.01"', "fig14-clamped-30deg", "mujoco", {"M[phi,phi]"},
                 "model", "armature", False),
    "frictionloss": ('damping="3.5"', 'damping="3.5" frictionloss="0.5"', "fig14-clamped-30deg", "mujoco",
                     {"D[phi]"}, "model", "dry friction", False),
    # The hub's dry friction: representable (the reference's hub_coulomb_Nm, static = kinetic as the file holds).
    "hub-frictionloss": ('<joint name="wheel_hinge" type="hinge" axis="0 1 0" frictionloss="0"/>',
                         '<joint name="wheel_hinge" type="hinge" axis="0 1 0" frictionloss="0.5"/>',
                         "fig8-closed-loop", "mujoco", {"D[theta]", "D[phi]"}, "model", "hub_coulomb_Nm", True),
    "tyre-radius": ('size="0.203 0.02"', 'size="0.213 0.02"', "small-angle-5deg", "mujoco-contact",
                    {"M[theta,theta]"}, "model", "rw", False),
    "tyre-friction": ('friction="1 0 0"', 'friction="0.3 0 0"', "fig8-closed-loop-motor", "mujoco-contact", set(),
                      "slip", "mu_tyre", True),
    "gravity": ('autolimits="true"/>', 'autolimits="true"/>\n  <option gravity="0 0 -9"/>', "fig14-clamped-30deg",
                "mujoco", {"G[phi]"}, "model", "g", True),
    "extra-body": (*LAMP_MJCF, "fig14-clamped-30deg", "mujoco", {"M[phi,phi]", "G[phi]"}, "model", "mf", True),
}
URDF_EDITS = {
    "wheel-mass": ('<mass value="7.0"/>', '<mass value="7.35"/>', "small-angle-5deg", "pybullet", {"M[theta,theta]"},
                   "model", "mw", True),
    "frame-mass": ('<mass value="15.0"/>', '<mass value="15.75"/>', "fig14-clamped-30deg", "pybullet",
                   {"M[phi,phi]", "G[phi]"}, "model", "mf", True),
    "frame-iyy": ('ixx="0.45" ixy="0" ixz="0" iyy="0.45"', 'ixx="0.4725" ixy="0" ixz="0" iyy="0.4725"',
                  "fig14-clamped-30deg", "pybullet", {"M[phi,phi]"}, "model", "If", True),
    "wheel-iyy": ('ixx="0.07225" ixy="0" ixz="0" iyy="0.1445" iyz="0" izz="0.07225"',
                  'ixx="0.0758625" ixy="0" ixz="0" iyy="0.151725" iyz="0" izz="0.0758625"', "small-angle-5deg",
                  "pybullet", {"M[theta,theta]"}, "model", "Iw", True),
    "com-z": (FRAME_INERTIAL_URDF, FRAME_INERTIAL_URDF.replace("0 0 0.3", "0 0 0.315"), "fig14-clamped-30deg",
              "pybullet", {"M[phi,phi]", "G[phi]"}, "model", "rf", True),
    "com-x": (FRAME_INERTIAL_URDF, FRAME_INERTIAL_URDF.replace("0 0 0.3", "0.02 0 0.3"), "fig14-clamped-30deg",
              "pybullet", {"G[phi]"}, "model", "off its axis", False),
    "rotated-inertia": (FRAME_INERTIAL_URDF, FRAME_INERTIAL_URDF.replace('rpy="0 0 0"', 'rpy="1.5707963267948966 0 0"'),
                        "fig14-clamped-30deg", "pybullet", {"M[phi,phi]"}, "model", "If", True),
    "pitch-damping": ('<dynamics damping="3.5" friction="0"/>', '<dynamics damping="3.675" friction="0"/>',
                      "fig14-clamped-30deg", "pybullet", {"D[phi]"}, "model", "mu_phi", True),
    "hinge-damping": ('<axis xyz="0 1 0"/>\n    <dynamics damping="0" friction="0.0"/>',
                      '<axis xyz="0 1 0"/>\n    <dynamics damping="0.05" friction="0.0"/>', "fig8-closed-loop",
                      "pybullet", {"D[theta]", "D[phi]"}, "model", "couples theta and phi", False),
    "dry-friction": ('<dynamics damping="3.5" friction="0"/>', '<dynamics damping="3.5" friction="0.5"/>',
                     "fig14-clamped-30deg", "pybullet", {"D[phi]"}, "model", "dry friction", False),
    "hub-friction": ('<axis xyz="0 1 0"/>\n    <dynamics damping="0" friction="0.0"/>',
                     '<axis xyz="0 1 0"/>\n    <dynamics damping="0" friction="0.5"/>', "fig8-closed-loop", "pybullet",
                     {"D[theta]", "D[phi]"}, "model", "hub_coulomb_Nm", True),
    "sphere-radius": ('<sphere radius="0.203"/>', '<sphere radius="0.213"/>', "small-angle-5deg", "pybullet",
                      {"M[theta,theta]"}, "model", "rw", False),
    "lateral-friction": ('<lateral_friction value="1.0"/>', '<lateral_friction value="0.3"/>',
                         "fig8-closed-loop-motor", "pybullet", set(), "slip", "mu_tyre", True),
    "extra-link": (*LAMP_URDF, "fig14-clamped-30deg", "pybullet", {"M[phi,phi]", "G[phi]"}, "model", "mf", True),
}
FLAGS = {"mjcf": (MJCF, ".xml", MJCF_EDITS), "urdf": (URDF, ".urdf", URDF_EDITS)}
CASES = [(flag, name) for flag, (_, _, edits) in FLAGS.items() for name in edits]


def _edited(tmp_path: Path, flag: str, name: str) -> Path:
    text, suffix, edits = FLAGS[flag]
    old, new = edits[name][:2]
    assert text.count(old) == 1, f"{flag} {name}: {old!r} must occur once"
    path = tmp_path / f"{name}{suffix}"
    path.write_text(text.replace(old, new))
    return path


def _run(tmp_path: Path, *args: str) -> tuple[int, dict]:
    out = tmp_path / "rep"
    code = main([*args, *SHORT, "--out", str(out), "--quiet"])
    return code, json.loads((out / "summary.json").read_text())


@pytest.mark.parametrize("flag, name", CASES, ids=[f"{f}-{n}" for f, n in CASES])
def test_a_physical_edit_is_flagged_named_and_on_the_card(tmp_path, capsys, flag, name):
    _, _, edits = FLAGS[flag]
    _, _, scenario, simulator, terms, cause, card_item, _ = edits[name]
    path = _edited(tmp_path, flag, name)
    code, summary = _run(tmp_path, "--simulator", simulator, "--scenario", scenario, f"--{flag}", str(path))
    (result,) = summary["results"]
    assert code == 1 and result["verdict"] == "flagged" and result["expected_verdict"] == "agree", result["diagnosis"]
    assert cause in result["diagnosis_causes"], result["diagnosis_causes"]
    named = {t["term"] for t in result["diagnosis_terms"]}
    assert terms <= named, (named, result["diagnosis"])
    (card,) = summary["model_cards"]
    assert card["file"] == str(path) and len(card["sha256"]) == 64
    differences = {d["key"] for d in card["differences"]}
    assert card_item in differences or any(card_item in n for n in card["not_representable"]), card
    capsys.readouterr()


REPRESENTABLE = [(f, n) for f, n in CASES if FLAGS[f][2][n][7]]


@pytest.mark.parametrize("flag, name", REPRESENTABLE, ids=[f"{f}-{n}" for f, n in REPRESENTABLE])
def test_the_reference_from_the_model_makes_the_edit_agree(tmp_path, capsys, flag, name):
    """With the reference built from the file's own card only engine differences remain: the edit agrees.
    (Traction is not the reference's physics: a tyre friction of 0.3 still slips, which the reference notes.)"""
    _, _, edits = FLAGS[flag]
    _, _, scenario, simulator, _, cause, _, _ = edits[name]
    path = _edited(tmp_path, flag, name)
    code, summary = _run(tmp_path, "--simulator", simulator, "--scenario", scenario, f"--{flag}", str(path),
                         "--reference-from-model")
    (result,) = summary["results"]
    assert code == 0, result
    if cause == "slip":
        assert result["verdict"] == "flagged" and result["diagnosis_causes"][0] == "slip"  # (it may hop, too)
        assert summary["reference_notes"] and summary["reference_notes"][0]["kind"] == "traction"
    else:
        assert result["verdict"] == "agree", result["diagnosis"]
    assert not summary["model_cards"][0]["differences"]
    capsys.readouterr()


def test_what_the_model_cannot_represent_is_expected_with_the_reference_from_the_model(tmp_path, capsys):
    path = _edited(tmp_path, "mjcf", "com-x")
    code, summary = _run(tmp_path, "--simulator", "mujoco", "--scenario", "fig14-clamped-30deg", "--scenario",
                         "small-angle-5deg", "--mjcf", str(path), "--reference-from-model")
    assert code == 0
    for r in summary["results"]:
        assert r["expected_verdict"] == "flagged" and "cannot represent" in r["expected_reason"]
        assert r["verdict"] == "flagged" and "model" in r["diagnosis_causes"]
    capsys.readouterr()


@pytest.mark.parametrize("flag", FLAGS)
def test_an_unedited_copy_agrees_everywhere(tmp_path, capsys, flag):
    text, suffix, _ = FLAGS[flag]
    path = tmp_path / f"copy{suffix}"
    path.write_text(text)
    sims = {"mjcf": ["mujoco", "mujoco-contact"], "urdf": ["pybullet"]}[flag]
    code, summary = _run(tmp_path, *[a for s in sims for a in ("--simulator", s)], "--scenario", "fig8-closed-loop",
                         "--scenario", "fig14-clamped-30deg", f"--{flag}", str(path))
    assert code == 0 and {r["verdict"] for r in summary["results"]} == {"agree"}
    (card,) = summary["model_cards"]
    assert card["differences"] == [] and card["not_representable"] == []
    capsys.readouterr()


def test_a_scenario_that_changes_the_plant_does_not_reach_a_file_simulated_as_written(tmp_path, capsys):
    """fig9-unpowered-hold gives the hub static friction; an unedited copy of the MJCF has none (frictionloss 0) and
    is simulated as written: its frame falls where the reference's is held. That is expected, said to be the
    file's, and the diagnosis leads with it; a file with the same dry friction as the scenario's kinetic value
    still differs (a file holds one friction: static = kinetic), the scenario without a plant change agrees."""
    path = tmp_path / "copy.xml"
    path.write_text(MJCF)
    code, summary = _run(tmp_path, "--simulator", "mujoco", "--scenario", "fig9-unpowered-hold", "--scenario",
                         "fig8-closed-loop", "--mjcf", str(path))
    hold, plain = summary["results"]
    assert code == 0 and plain["verdict"] == plain["expected_verdict"] == "agree"
    assert hold["verdict"] == hold["expected_verdict"] == "flagged" and hold["diagnosis_causes"][0] == "model"
    reason = hold["expected_reason"]
    assert "hub_coulomb_Nm = 3.078 (the file: 0)" in reason and str(path) in reason and "as written" in reason
    assert hold["diagnosis"].startswith("Scenario fig9-unpowered-hold changes the plant")
    capsys.readouterr()


def test_the_tyre_radius_edit_shows_the_models_own_inconsistency(tmp_path, capsys):
    """A tyre 1 cm larger, with the rolling tendon left at 0.203 m: the contact simulator rolls on the tyre (and is
    flagged above), the ideal one on the tendon, and the card says the two disagree."""
    path = _edited(tmp_path, "mjcf", "tyre-radius")
    assert card_main([str(path), "--json"]) == 0
    card = json.loads(capsys.readouterr().out)
    assert {d["key"]: d["model"] for d in card["differences"]} == {"rw": pytest.approx(0.213)}
    assert any("rolls on a radius of 0.203 m, the tyre is 0.213 m" in n for n in card["not_representable"])


def test_the_model_card_command_prints_the_card_without_simulating(tmp_path, capsys):
    path = _edited(tmp_path, "urdf", "frame-mass")
    assert card_main([str(path)]) == 0
    text = capsys.readouterr().out
    assert text.startswith(f"model card: {path} (PyBullet)") and "+5.00%" in text and "sha256: " in text
    assert "imposed by the suite:" in text and "gravity g = 9.81" in text
    assert card_main([str(tmp_path / "missing.urdf")]) == 2
    assert "URDF file not found" in capsys.readouterr().err


def test_the_model_files_are_named_in_the_report(tmp_path, capsys):
    path = _edited(tmp_path, "mjcf", "wheel-mass")
    out = tmp_path / "rep"
    main(["--simulator", "mujoco", "--scenario", "small-angle-5deg", "--mjcf", str(path), *SHORT, "--out", str(out),
          "--quiet"])
    for report in ("report.md", "report.html"):
        text = (out / report).read_text()
        assert f"Model card: {path}" in text and "+5.000%" in text
    capsys.readouterr()
