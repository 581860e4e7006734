"""Pinocchio as an independent, term-level check of the URDF (``unicycle_xval.engines.pinocchio_terms``): its M, C and G of
``models/unicycle.urdf``, and of a URDF generated for parameters far from Table 1, at random states equal the
consistent ``lagrange`` model's (less the URDF's two 1e-9 kg carriages, accounted for from the constants) and
PyBullet's own terms of the same file, to round-off.

Without Pinocchio (the package ``pin``) these tests skip, except under CI on a platform where ``pyproject.toml``
declares it (a test extra): there a missing package is a failure.
"""

from __future__ import annotations

import importlib
import math
import os
import sys

import numpy as np
import pytest

from unicycle_xval import model_file
from unicycle_xval.core.dynamics import AnalyticModel
from unicycle_xval.engines.planar import JOINTS, rolling_jacobian
from unicycle_xval.core.params import DEFAULT, Params
from unicycle_xval.core.plant import DynamicsTerms
from unicycle_xval.core.simulators import make_plant
from unicycle_xval.engines.urdf import CARRIAGE_MASS, LINKS, urdf_text

#: Where pyproject.toml declares pin (a test extra): where it publishes wheels, Linux and macOS.
PIN_DECLARED = sys.platform in ("linux", "darwin")

#: A parameter set far from Table 1 in every plant value.
CUSTOM = DEFAULT.replace(plant={"rw": 0.25, "rf": 0.35, "mw": 9.0, "mf": 20.0, "If": 0.6, "Iw": 0.25,
                                "mu_phi": 2.0, "mu_theta": 0.3, "g": 9.0})
#: Each term's largest difference relative to its size (floor 1 in SI units) that counts as round-off.
ROUND_OFF = 1e-12


def require(module: str, *, package: str, declared: bool):
    """``module`` imported; if it is missing, a skip that says why, except under CI (the environment variable CI
    set) where the package is a declared dependency of this platform: there, a failure."""
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        if os.environ.get("CI") and declared:
            pytest.fail(f"{package} is a declared dependency on this platform but `import {module}` fails under CI "
                        f"({exc})", pytrace=False)
        where = "" if declared else " (and has no wheel for this platform)"
        pytest.skip(f"`import {module}` fails: {package} is not installed{where}; pip install {package}")


@pytest.fixture(scope="module")
def pin():
    return require("pinocchio", package="pin", declared=PIN_DECLARED)


@pytest.fixture(scope="module")
def pt(pin):
    return importlib.import_module("unicycle_xval.engines.pinocchio_terms")


@pytest.fixture(scope="module")
def urdfs(tmp_path_factory):
    """name -> (URDF path, the parameters it was written from): the checked-in file and a generated one."""
    custom = tmp_path_factory.mktemp("urdf") / "custom.urdf"
    custom.write_text(urdf_text(CUSTOM.plant), encoding="utf-8")
    return {"checked-in": (model_file("unicycle.urdf"), DEFAULT), "custom": (custom, CUSTOM)}


def _states(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-math.pi, math.pi, (n, 2)), rng.uniform(-10, 10, (n, 2))])


def _carriage_correction(params: Params) -> float:
    """What the URDF's carriages add to M[theta,theta] [kg m^2]: each carriage link (CARRIAGE_MASS) translates with
    slide_x = rw theta, so it adds CARRIAGE_MASS rw^2; they never rotate (the hinges are below them), so their
    CARRIAGE_INERTIA does not enter, and they do not move vertically while rolling (slide_z = 0), so G is
    untouched."""
    carriages = [link for link in LINKS if link.startswith("carriage")]
    assert carriages == ["carriage_x", "carriage_z"]
    return len(carriages) * CARRIAGE_MASS * params.plant.rw**2


def _lagrange(params: Params, state: np.ndarray, *, carriages: bool) -> DynamicsTerms:
    model = AnalyticModel(params.plant, "lagrange")
    q, qd = state[:2], state[2:]
    mass = model.mass_matrix(q)
    if carriages:
        mass[0, 0] += _carriage_correction(params)
    return DynamicsTerms(mass, model.bias(q, qd), model.gravity(q))


def test_the_package_imports_without_pinocchio_and_the_call_says_what_is_missing(monkeypatch):
    """Needs no Pinocchio: it is hidden from the import system."""
    for name in [m for m in sys.modules if m == "pinocchio" or m.startswith("pinocchio.")] or ["pinocchio"]:
        monkeypatch.setitem(sys.modules, name, None)
    monkeypatch.delitem(sys.modules, "unicycle_xval.engines.pinocchio_terms", raising=False)
    module = importlib.import_module("unicycle_xval.engines.pinocchio_terms")
    module._model.cache_clear()
    with pytest.raises(ModuleNotFoundError, match="pinocchio"):
        module.urdf_terms(model_file("unicycle.urdf"), np.zeros(4), rw=DEFAULT.plant.rw)


def test_pinocchio_reads_the_urdf_as_the_suite_writes_it(pin, pt, urdfs):
    for path, params in urdfs.values():
        p = params.plant
        model, _, order = pt.load(path)
        kinds = {model.names[i]: model.joints[i].shortname() for i in range(1, model.njoints)}
        assert kinds == {"slide_x": "JointModelPX", "slide_z": "JointModelPZ", "pitch": "JointModelRUBY",
                         "wheel_hinge": "JointModelRUBY"}  # continuous: unbounded revolute, (cos, sin)
        assert (model.nq, model.nv) == (6, 4)
        assert sorted(order.tolist()) == [0, 1, 2, 3]
        masses = {model.names[i]: model.inertias[i].mass for i in range(1, model.njoints)}
        assert masses == {"slide_x": CARRIAGE_MASS, "slide_z": CARRIAGE_MASS, "pitch": p.mf, "wheel_hinge": p.mw}
        frame = model.inertias[model.getJointId("pitch")]
        np.testing.assert_allclose(frame.lever, [0.0, 0.0, p.rf], rtol=0, atol=1e-15)
        assert frame.inertia[1, 1] == pytest.approx(p.If, rel=1e-14)
        assert model.inertias[model.getJointId("wheel_hinge")].inertia[1, 1] == pytest.approx(p.Iw, rel=1e-14)
        pt.urdf_terms(path, np.zeros(4), rw=p.rw, g=p.g)
        np.testing.assert_array_equal(model.gravity.linear, [0.0, 0.0, -p.g])  # set from the parameters


def test_continuous_joints_take_cos_and_sin_and_map_back(pin, pt):
    """A continuous joint has two position coordinates: the configuration is integrated from the neutral one by
    the joint coordinates, and pinocchio.difference gives them back."""
    model, _, order = pt.load(model_file("unicycle.urdf"))
    coords = np.array([0.4, 0.0, 0.7, -2.5])  # (x, z, pitch, wheel_hinge)
    v = np.zeros(model.nv)
    v[order] = coords
    q = pin.integrate(model, pin.neutral(model), v)
    pitch = model.joints[model.getJointId("pitch")].idx_q
    np.testing.assert_allclose(q[pitch:pitch + 2], [math.cos(0.7), math.sin(0.7)], rtol=0, atol=1e-15)
    np.testing.assert_allclose(pin.difference(model, pin.neutral(model), q)[order], coords, rtol=0, atol=1e-14)


def test_the_symmetrised_mass_matrix_is_the_one_inverse_dynamics_uses(pin, pt):
    """crba fills the upper triangle; its symmetrised copy with nonLinearEffects reproduces RNEA at random
    accelerations, so neither the symmetrisation nor the (cos, sin) configuration is wrong."""
    model, data, _ = pt.load(model_file("unicycle.urdf"))
    rng = np.random.default_rng(2)
    for _ in range(10):
        q = pin.integrate(model, pin.neutral(model), rng.uniform(-2, 2, model.nv))
        v, a = rng.uniform(-5, 5, model.nv), rng.uniform(-5, 5, model.nv)
        upper = pin.crba(model, data, q)
        mass = np.triu(upper) + np.triu(upper, 1).T
        tau = mass @ a + pin.nonLinearEffects(model, data, q, v)
        np.testing.assert_allclose(tau, pin.rnea(model, data, q, v, a), rtol=0, atol=1e-12)


@pytest.mark.parametrize("which", ["checked-in", "custom"])
def test_pinocchios_terms_of_the_urdf_are_lagrange(pt, urdfs, which):
    path, params = urdfs[which]
    p = params.plant
    for state in _states(60, 4):
        got = pt.urdf_terms(path, state, rw=p.rw, g=p.g)
        worst = pt.term_differences(got, _lagrange(params, state, carriages=True))
        assert set(worst) == {"M", "C", "G"} and max(worst.values()) < ROUND_OFF, (state, worst)
        # without the correction only M[theta,theta] is off, by exactly the carriages' share
        bare = _lagrange(params, state, carriages=False)
        diff = got.M - bare.M
        assert diff[0, 0] == pytest.approx(_carriage_correction(params), rel=1e-3)
        assert abs(diff[0, 1]) < 1e-14 and abs(diff[1, 1]) < 1e-14


@pytest.mark.parametrize("which", ["checked-in", "custom"])
def test_pinocchio_and_pybullet_agree_on_the_same_urdf(pt, urdfs, which):
    """Two independent rigid-body codes on one file: PyBullet's own terms (calculateMassMatrix,
    calculateInverseDynamics; its adapter writes the URDF from the same parameters) equal Pinocchio's, carriages
    and all, with no correction."""
    path, params = urdfs[which]
    p = params.plant
    with make_plant("pybullet", params) as pybullet:
        for actuation in ("paper", "motor"):
            for state in _states(30, 6):
                worst = pt.term_differences(pt.urdf_terms(path, state, rw=p.rw, g=p.g),
                                            pybullet.terms(state, actuation=actuation))
                assert max(worst.values()) < ROUND_OFF, (state, worst)


def test_term_differences_are_relative_to_each_terms_size():
    """Needs no Pinocchio."""
    pt = importlib.import_module("unicycle_xval.engines.pinocchio_terms")
    a = DynamicsTerms(np.eye(2) * 2.0, np.array([0.0, 1e-3]), np.array([0.0, 40.0]), None, np.array([0.0, 1.0]))
    b = DynamicsTerms(np.eye(2) * 2.0 + 1e-6, np.array([0.0, 0.0]), np.array([0.0, 44.0]), np.zeros(2),
                      np.array([0.0, 1.0]))
    d = pt.term_differences(a, b)
    assert set(d) == {"M", "C", "G", "B"}  # D: one side has none
    assert d["M"] == pytest.approx(1e-6 / 2.000001) and d["C"] == pytest.approx(1e-3) and d["B"] == 0.0
    assert d["G"] == pytest.approx(4.0 / 44.0)


def test_a_urdf_without_the_suites_joints_is_refused(pt, tmp_path):
    text = urdf_text(DEFAULT.plant).replace('name="wheel_hinge"', 'name="spin"')
    path = tmp_path / "renamed.urdf"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ValueError, match=r"renamed\.urdf: Pinocchio finds the joints .*spin.*not the suite's"):
        pt.urdf_terms(path, np.zeros(4), rw=DEFAULT.plant.rw)


def test_the_projection_is_the_planar_rolling_jacobian():
    """The projection the module uses: slide_x = rw theta, slide_z = 0, pitch = phi, wheel_hinge = theta - phi."""
    np.testing.assert_array_equal(rolling_jacobian(0.2, JOINTS), [[0.2, 0.0], [0.0, 0.0], [0.0, 1.0], [1.0, -1.0]])
